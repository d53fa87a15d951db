"""Critical intensities: two exact routes agree, Monte Carlo confirms, the thesis is bracketed."""

import math

import numpy as np
import pytest

from labgyro.errors import InputError
from labgyro.ring import preset, ring_constants
from labgyro.stochastic import BrownianMotion, ConstantRate, RingSDE, simulate
from labgyro.stochastic.thresholds import (
    THESIS_DT,
    THESIS_STEPS,
    Criterion,
    ThresholdProblem,
    critical_intensity,
    growth_rates,
    thesis_relative_intensity,
    threshold_map,
)

from .conftest import UNIT_RING

MEMS = ring_constants(preset("mems"))
#: Table 4.1: per damping ratio, the largest raw intensity the thesis found stable and the
#: smallest it found unstable (the printed table is misaligned for zeta = 0.13).
TABLE_4_1_BRACKETS = {0.03: (83.0, 87.0), 0.08: (147.0, 152.0), 0.13: (188.0, 194.0)}


def test_mean_square_and_almost_sure_thresholds_agree_on_the_unit_ring():
    exact = critical_intensity(ThresholdProblem(UNIT_RING, "exact-ms", "ito", rate=0.3), 0.05)
    lyapunov = critical_intensity(
        ThresholdProblem(
            UNIT_RING, "lyapunov", "ito", rate=0.3, duration=400.0, steps=8000, paths=16
        ),
        0.05,
    )
    assert lyapunov.mu0 == pytest.approx(exact.mu0, rel=0.03)


def test_monte_carlo_confirms_the_exact_mean_square_threshold():
    mu_star = critical_intensity(ThresholdProblem(UNIT_RING, "exact-ms", "ito", rate=0.3), 0.05).mu0
    sde = RingSDE(
        UNIT_RING, "ito", 0.05, np.array([0.85, 1.15]) * mu_star, profile=ConstantRate(0.3)
    )
    result = simulate(
        sde,
        scheme="exponential",
        duration=60.0,
        steps=6000,
        paths=3000,
        seed=2,
        initial_state=(1, 0, 0, 0),
        keep="summary",
        records=30,
    )
    energy = np.mean(result.energy_norm**2, axis=1)  # (P, R)
    late = result.times >= 20.0
    slopes = [np.polyfit(result.times[late], np.log(e[late]), 1)[0] for e in energy]
    assert slopes[0] < 0 < slopes[1]


def test_the_thesis_procedure_brackets_its_own_table_4_1_points():
    """Milstein at dt = 6e-8 s through the ramp: stable at the lower, unstable at the upper mu0."""
    problem = ThresholdProblem(MEMS, "thesis", "ito")
    for zeta, bracket in TABLE_4_1_BRACKETS.items():
        stable, unstable = growth_rates(problem, zeta, np.array(bracket))
        assert stable < 0 < unstable, (zeta, stable, unstable)


def test_the_thesis_schemes_mean_square_threshold_falls_in_each_bracket():
    problem = ThresholdProblem(MEMS, "scheme-ms", "ito", scheme="milstein", dt=THESIS_DT)
    for zeta, (low, high) in TABLE_4_1_BRACKETS.items():
        assert low < critical_intensity(problem, zeta).mu0 < high


def test_the_exact_thresholds_lie_above_the_thesis_by_the_explicit_schemes_bias():
    exact = ThresholdProblem(MEMS, "exact-ms", "ito")
    for zeta, (_, unstable) in TABLE_4_1_BRACKETS.items():
        threshold = critical_intensity(exact, zeta).mu0
        assert threshold > unstable  # the thesis's first unstable point is stable in truth
        # and it is where the averaged balance theta^2 / 4 = zeta w0 puts it
        assert threshold == pytest.approx(
            math.sqrt(zeta * MEMS.stationary_frequency) / MEMS.gamma, rel=2e-3
        )


def test_no_mean_square_threshold_in_the_stratonovich_reading_within_the_search():
    result = critical_intensity(ThresholdProblem(MEMS, "exact-ms", "stratonovich"), 0.03)
    assert math.isinf(result.mu0) and result.searched_to > 1000 * 90


def test_the_thesis_relative_intensity_is_mu0_times_the_largest_increment_over_the_rate():
    largest = np.max(np.abs(BrownianMotion(0, 1).increments(THESIS_STEPS, THESIS_DT)))
    assert thesis_relative_intensity(65.0, 2 * math.pi) == pytest.approx(
        65.0 * largest / (2 * math.pi)
    )
    # The thesis's pairs (65, 0.0114), (129, 0.0225), (168, 0.0294) imply one max|dW| ...
    implied = [mu * 2 * math.pi / mu0 for mu0, mu in [(65, 0.0114), (129, 0.0225), (168, 0.0294)]]
    assert max(implied) / min(implied) < 1.01
    # ... of about 4.5 standard deviations: the typical largest of 150000 normal draws.
    assert 4.0 < np.mean(implied) / math.sqrt(THESIS_DT) < 5.0
    assert 4.0 < largest / math.sqrt(THESIS_DT) < 5.5


@pytest.mark.parametrize("executor", ["local", "dask"])
def test_executors_give_the_serial_results(executor):
    problem = ThresholdProblem(MEMS, "exact-ms", "ito")
    zetas = (0.02, 0.05, 0.09)
    serial = threshold_map(problem, zetas, executor="serial")
    if executor == "dask":
        import distributed  # the "distributed" extra, installed by CI

        with distributed.LocalCluster(
            n_workers=1, threads_per_worker=1, processes=False, dashboard_address=None
        ) as cluster:
            results = threshold_map(
                problem, zetas, executor="dask", scheduler=cluster.scheduler_address
            )
    else:
        results = threshold_map(problem, zetas, executor="local")
    assert [r.mu0 for r in results] == [r.mu0 for r in serial]
    assert [r.zeta for r in results] == list(zetas)


@pytest.mark.parametrize(
    "call, message",
    [
        (lambda: threshold_map(ThresholdProblem(MEMS, "exact-ms", "ito"), ()), "grid is empty"),
        (
            lambda: threshold_map(ThresholdProblem(MEMS, "exact-ms", "ito"), (0.05, -0.01)),
            "damping ratio -0.01",
        ),
        (
            lambda: critical_intensity(ThresholdProblem(MEMS, "exact-ms", "ito"), 0.0),
            "not stable even without noise",
        ),
        (lambda: ThresholdProblem(MEMS, "bisection", "ito"), "bisection"),
        (
            lambda: threshold_map(
                ThresholdProblem(MEMS, "exact-ms", "ito"), (0.05, 0.06), executor="cloud"
            ),
            "unknown executor 'cloud'",
        ),
        (
            lambda: threshold_map(
                ThresholdProblem(MEMS, "exact-ms", "ito"), (0.05, 0.06), executor="dask"
            ),
            "--scheduler",
        ),
    ],
)
def test_bad_threshold_input_is_refused(call, message):
    with pytest.raises(InputError) as raised:
        call()
    assert message in str(raised.value)


def test_criterion_names():
    assert [c.value for c in Criterion] == ["exact-ms", "scheme-ms", "lyapunov", "thesis"]
