"""On demand: python -m pytest tests/benchmarks -m benchmark -s."""

import pytest

from labgyro.bench import rosenstein


@pytest.mark.benchmark
def test_rosenstein_benchmark():
    results = rosenstein.run()
    for result in results:
        print(result.as_dict())
    assert len(results) == 3
