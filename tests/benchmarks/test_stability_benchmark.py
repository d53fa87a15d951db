"""On demand: ``pytest tests/benchmarks -m benchmark -s``, or ``labgyro bench stability``."""

import pytest

from labgyro.bench import stability


@pytest.mark.benchmark
def test_exact_boundary_against_the_thesis_bisection_side_by_side():
    results = stability.run(progress=print)
    for result in results:
        print(f"{result.name:<70} {result.value:>10.4g} {result.unit:<4} {result.ratio}")
    assert [r.unit for r in results] == ["s", "s"] and all(r.value > 0 for r in results)
