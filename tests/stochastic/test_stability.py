"""Mean-square and almost-sure stability against Monte Carlo, eigenvalues and each other."""

import math

import numpy as np
import pytest

from labgyro.errors import InputError
from labgyro.ring import preset, ring_constants
from labgyro.stochastic import ConstantRate, RingSDE, simulate
from labgyro.stochastic.stability import (
    lyapunov_exponent,
    mean_square_growth_rate,
    scheme_mean_square_growth_rate,
)

from .conftest import UNIT_RING

MEMS = ring_constants(preset("mems"))


def unit_sde(zeta, mu0, interpretation="ito", rate=0.3):
    return RingSDE(UNIT_RING, interpretation, zeta, mu0, profile=ConstantRate(rate))


def monte_carlo_ms_rate(sde, scheme, dt, duration, paths=4000, seed=3):
    """Slope of log E|X|^2 (energy-weighted, w0 = 1) over the second half of a run."""
    result = simulate(
        sde,
        scheme=scheme,
        duration=duration,
        steps=round(duration / dt),
        paths=paths,
        seed=seed,
        initial_state=(1, 0, 0, 0),
        keep="summary",
        records=40,
    )
    energy = np.mean(result.energy_norm[0] ** 2, axis=0)
    late = result.times >= duration / 2
    return np.polyfit(result.times[late], np.log(energy[late]), 1)[0]


@pytest.mark.parametrize("interpretation", ["ito", "stratonovich"])
def test_exact_mean_square_rate_agrees_with_monte_carlo(interpretation):
    sde = unit_sde(0.05, 0.35, interpretation)
    exact = mean_square_growth_rate(sde)[0]
    estimate = monte_carlo_ms_rate(sde, "exponential", dt=2e-3, duration=30.0)
    assert estimate == pytest.approx(exact, abs=0.1 * abs(exact) + 0.01)


@pytest.mark.parametrize("scheme, dt", [("milstein", 0.05), ("euler", 0.05), ("exponential", 1.0)])
def test_each_schemes_mean_square_rate_agrees_with_its_own_monte_carlo(scheme, dt):
    """The E[S (x) S] operator, checked against the scheme itself at a coarse step."""
    sde = unit_sde(0.05, 0.35)
    predicted = scheme_mean_square_growth_rate(sde, scheme, dt)[0]
    if scheme != "exponential":  # a step where the explicit schemes are visibly biased
        assert abs(predicted - mean_square_growth_rate(sde)[0]) > 0.005
    estimate = monte_carlo_ms_rate(sde, scheme, dt=dt, duration=30.0)
    assert estimate == pytest.approx(predicted, abs=0.1 * abs(predicted) + 0.01)


@pytest.mark.parametrize("scheme", ["euler", "milstein", "exponential"])
def test_each_schemes_mean_square_rate_converges_to_the_exact_one(scheme):
    sde = unit_sde(np.array([0.02, 0.05]), np.array([0.1, 0.4]))
    exact = mean_square_growth_rate(sde)
    errors = [
        np.max(np.abs(scheme_mean_square_growth_rate(sde, scheme, dt) - exact))
        for dt in (1e-2, 1e-3)
    ]
    assert errors[1] < errors[0] and errors[1] < 2e-3


def test_explicit_schemes_mean_square_bias_at_the_thesis_step_is_w0_squared_dt():
    """|1 + i w0 h|^2 = 1 + (w0 h)^2 per step: the mean-square rate rises by w0^2 h."""
    sde = RingSDE(MEMS, "ito", 1e-3, 0.0, profile=ConstantRate(2 * math.pi))
    dt, w0 = 0.009 / 150000, MEMS.stationary_frequency
    exact = mean_square_growth_rate(sde)[0]
    assert exact == pytest.approx(-2e-3 * w0, rel=1e-3)
    for scheme in ["euler", "milstein"]:
        biased = scheme_mean_square_growth_rate(sde, scheme, dt)[0]
        assert biased - exact == pytest.approx(w0**2 * dt, rel=0.02)
    assert scheme_mean_square_growth_rate(sde, "exponential", dt)[0] == pytest.approx(
        exact, rel=1e-5
    )


def test_almost_sure_exponent_without_noise_is_the_largest_real_eigenvalue():
    sde = unit_sde(0.05, 0.0, rate=0.4)
    # the two modes decay at nearly equal rates: wait until the slower one dominates
    estimate = lyapunov_exponent(sde, duration=3000.0, steps=3000, paths=2, transient=1500.0)
    largest = np.max(np.linalg.eigvals(sde.drift(0.0)[0]).real)
    np.testing.assert_allclose(estimate.exponents, largest, rtol=2e-3)


def test_mean_square_stability_implies_a_negative_almost_sure_exponent():
    """Below the exact mean-square threshold, in every case tried, the paths decay."""
    zetas = np.array([0.01, 0.03, 0.05, 0.1, 0.03, 0.05])
    mu0s = np.array([0.05, 0.15, 0.2, 0.3, 0.2, 0.25])
    for interpretation in ["ito", "stratonovich"]:
        sde = unit_sde(zetas, mu0s, interpretation)
        assert np.all(mean_square_growth_rate(sde) < 0)
        estimate = lyapunov_exponent(sde, duration=200.0, steps=20000, paths=8, transient=20.0)
        assert np.all(estimate.interval[:, 1] < 0), estimate.interval


def test_lyapunov_interval_covers_the_mean_and_narrows_with_paths():
    sde = unit_sde(0.05, 0.3)
    few = lyapunov_exponent(sde, duration=100.0, steps=10000, paths=4, seed=1)
    many = lyapunov_exponent(sde, duration=100.0, steps=10000, paths=64, seed=1)
    for estimate in (few, many):
        assert estimate.interval[0, 0] < estimate.mean[0] < estimate.interval[0, 1]
    assert np.diff(many.interval[0]) < np.diff(few.interval[0])


@pytest.mark.parametrize(
    "call, message",
    [
        (
            lambda: lyapunov_exponent(unit_sde(0.05, 0.1), duration=10.0, steps=100, paths=1),
            "paths 1",
        ),
        (
            lambda: lyapunov_exponent(
                unit_sde(0.05, 0.1), duration=10.0, steps=100, transient=20.0
            ),
            "leaves nothing",
        ),
        (
            lambda: scheme_mean_square_growth_rate(unit_sde(0.05, 0.1), "milstein", 0.0),
            "time step 0.0",
        ),
        (lambda: scheme_mean_square_growth_rate(unit_sde(0.05, 0.1), "rk4", 0.1), "rk4"),
    ],
)
def test_bad_stability_input_is_refused(call, message):
    with pytest.raises(InputError) as raised:
        call()
    assert message in str(raised.value)
