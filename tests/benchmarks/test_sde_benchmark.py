"""On demand: ``python -m pytest tests/benchmarks -m benchmark -s`` (or ``labgyro bench sde``)."""

import pytest

from labgyro.bench import sde


@pytest.mark.benchmark
def test_sde_benchmark_prints_rates_and_ratios_side_by_side():
    results = sde.run(progress=lambda name: print(f"measuring: {name}"))
    for result in results:
        print(f"{result.name:<62} {result.value:>12.4g} {result.unit:<13} {result.ratio}")
    rates = [r for r in results if r.unit == "path-steps/s"]
    assert len(rates) == 5 and all(r.value > 0 for r in rates)
    # accuracy, not speed: fewer steps of the exponential scheme still beat Milstein's error
    growth = [r for r in results if "growth-rate error" in r.name and r.ratio is not None]
    assert all(r.ratio > 10 for r in growth)
