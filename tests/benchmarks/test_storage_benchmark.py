"""On demand: ``python -m pytest tests/benchmarks -m benchmark -s``; ``labgyro bench storage``."""

import pytest

from labgyro.bench import storage


@pytest.mark.benchmark
def test_storage_benchmark_prints_throughput_memory_and_slice_time():
    results = storage.run(progress=lambda name: print(f"measuring: {name}"))
    for result in results:
        print(f"{result.name:<75} {result.value:>12.4g} {result.unit:<10} {result.ratio}")
    units = [result.unit for result in results]
    assert units == ["samples/s", "MB", "MB", "MB", "s"]
    assert all(result.value > 0 for result in results)
