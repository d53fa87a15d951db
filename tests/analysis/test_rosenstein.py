"""Rosenstein's largest Lyapunov exponent against systems whose exponent is known."""

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from labgyro.analysis import largest_lyapunov_exponent, nearest_neighbours
from labgyro.errors import InputError

#: Largest exponent of the Lorenz system (10, 28, 8/3), 1/s (Sprott 2003: 0.9056).
LORENZ_EXPONENT = 0.9056

#: Largest exponent of the Henon map (1.4, 0.3), per iteration (Sprott 2003: 0.41922).
HENON_EXPONENT = 0.41922


@pytest.mark.parametrize("dimension", [1, 2, 5])
def test_logistic_map_doubles_separations_every_step(logistic_series, dimension):
    result = largest_lyapunov_exponent(logistic_series, 1.0, dimension=dimension, delay=1)
    assert result.exponent == pytest.approx(math.log(2.0), rel=0.1)


@pytest.mark.parametrize("dimension", [2, 5])
def test_henon_map(henon_series, dimension):
    result = largest_lyapunov_exponent(henon_series, 1.0, dimension=dimension, delay=1)
    assert result.exponent == pytest.approx(HENON_EXPONENT, rel=0.1)


def test_the_exponent_is_per_second_through_the_sampling_rate(henon_series):
    """One iteration every 1 ms: 419 1/s. (The thesis's fs = N/h would give N times more.)"""
    result = largest_lyapunov_exponent(henon_series, 1000.0, dimension=2, delay=1)
    assert result.exponent == pytest.approx(1000.0 * HENON_EXPONENT, rel=0.1)
    np.testing.assert_allclose(result.time, np.arange(result.divergence.size) / 1000.0)


def test_lorenz_system_with_the_mutual_information_delay(lorenz_series):
    result = largest_lyapunov_exponent(lorenz_series, 100.0)
    assert result.exponent == pytest.approx(LORENZ_EXPONENT, rel=0.1)
    assert result.dimension == 5
    assert 0.15 <= result.delay / 100.0 <= 0.2  # the first minimum of I(L), s


@pytest.mark.parametrize("zeta", [0.02, -0.02])
@pytest.mark.parametrize("phase", [0.0, 2.0])
def test_a_linear_oscillator_gives_its_decay_rate(damped_oscillation, zeta, phase):
    """The separation of two solutions is a solution: it decays (grows) as exp(-zeta w0 t).

    20 s at 1 kHz: the record decays by e^25, so averaging pairs that leave the record (as
    the thesis's code does) would halve the slope; the fixed set of pairs does not.
    """
    w0 = 2 * math.pi * 10.0
    x = damped_oscillation(w0, zeta, 1000.0, 20.0, phase)
    result = largest_lyapunov_exponent(x, 1000.0)
    assert result.exponent == pytest.approx(-zeta * w0, rel=0.1)
    assert result.mean_period.seconds == pytest.approx(0.1, rel=0.05)


@pytest.mark.parametrize("seed", [1, 2])
def test_a_noisy_decay_at_the_rigs_sampling(damped_oscillation, seed):
    """500 samples a period and noise of 1e-3 of the initial amplitude, over a 3 s decay."""
    w0 = 2 * math.pi * 10.0
    x = damped_oscillation(w0, 0.02, 5000.0, 3.0)
    x += 1e-3 * np.random.default_rng(seed).standard_normal(x.size)
    result = largest_lyapunov_exponent(x, 5000.0)
    assert result.exponent == pytest.approx(-0.02 * w0, rel=0.1)


def test_a_given_fit_range_is_used(damped_oscillation):
    w0 = 2 * math.pi * 10.0
    x = damped_oscillation(w0, 0.05, 1000.0, 5.0)
    result = largest_lyapunov_exponent(x, 1000.0, steps=300, fit_range=(100, 300))
    assert result.fit_range == (100, 300)
    assert result.exponent == pytest.approx(-0.05 * w0, rel=0.02)


def test_divergence_is_in_the_unit_of_the_series(henon_series):
    """Scaling the series by s shifts d(k) by ln s and leaves the exponent alone."""
    first = largest_lyapunov_exponent(henon_series, 1.0, dimension=2, delay=1)
    scaled = largest_lyapunov_exponent(1e-6 * henon_series, 1.0, dimension=2, delay=1)
    np.testing.assert_allclose(scaled.divergence, first.divergence + math.log(1e-6), atol=1e-9)
    assert scaled.exponent == pytest.approx(first.exponent, rel=1e-9)


@pytest.mark.parametrize("exclusion", [0, 3, 40])
def test_tree_neighbours_are_the_brute_force_ones(exclusion):
    rng = np.random.default_rng(exclusion)
    points = np.cumsum(rng.standard_normal((600, 3)), axis=0)  # a walk: near in time, near
    found = nearest_neighbours(points, exclusion)
    distance = np.linalg.norm(points[:, None, :] - points[None, :, :], axis=2)
    index = np.arange(len(points))
    distance[np.abs(index[:, None] - index[None, :]) <= exclusion] = np.inf
    np.testing.assert_array_equal(found, np.argmin(distance, axis=1))


def test_white_noise_has_no_linear_region_to_fit():
    x = np.random.default_rng(7).standard_normal(5000)
    with pytest.raises(InputError, match="noise-like"):
        largest_lyapunov_exponent(x, 1.0, delay=1)


def test_a_short_series_says_how_many_samples_are_needed(henon_series):
    with pytest.raises(InputError, match=r"25 samples is too short: .* at least \d+ samples"):
        largest_lyapunov_exponent(henon_series[:25], 1.0, delay=1, steps=20)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"dimension": 0}, "embedding dimension 0 must be >= 1"),
        ({"delay": 0}, "embedding delay 0 must be >= 1"),
        ({"steps": 0}, "number of steps 0 must be >= 1"),
        ({"fit_range": (5, 5)}, r"last step of the fit range 5 must be in \[6, 20\]"),
        ({"fit_range": (3, 21)}, r"last step of the fit range 21 must be in \[4, 20\]"),
        ({"fit_range": (-1, 4)}, r"first step of the fit range -1 must be in \[0, 19\]"),
        ({"fit_range": (1.0, 4)}, "first step of the fit range 1.0 must be an integer"),
        ({"fit_range": 7}, "fit range 7 must be a pair"),
        ({"steps": 2}, "2 steps do not reach past the first mean period"),
    ],
)
def test_bad_parameters_are_refused(henon_series, kwargs, message):
    arguments = {"dimension": 2, "delay": 1, "steps": 20} | kwargs
    with pytest.raises(InputError, match=message):
        largest_lyapunov_exponent(henon_series, 1.0, **arguments)


@pytest.mark.parametrize("rate", [0.0, -5.0, math.nan, math.inf])
def test_sampling_rate_must_be_positive(henon_series, rate):
    with pytest.raises(InputError, match="sampling rate"):
        largest_lyapunov_exponent(henon_series, rate, delay=1)


@pytest.mark.parametrize(
    ("series", "message"),
    [(np.full(500, 1.0), "constant"), (np.r_[np.ones(250), np.nan, np.zeros(249)], "sample 250")],
)
def test_constant_or_non_finite_series_are_refused(series, message):
    with pytest.raises(InputError, match=message):
        largest_lyapunov_exponent(series, 1.0)


def test_an_exactly_repeating_series_is_refused():
    with pytest.raises(InputError, match="repeats itself exactly"):
        largest_lyapunov_exponent(np.tile([0.0, 1.0, 3.0], 200), 1.0, delay=1)


finite = st.floats(allow_nan=False, allow_infinity=False, width=64)


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(arrays(np.float64, st.integers(5, 400), elements=finite))
def test_any_finite_series_gives_a_finite_exponent_or_an_input_error(series):
    try:
        result = largest_lyapunov_exponent(series, 1.0)
    except InputError as error:
        assert str(error)
    else:
        assert math.isfinite(result.exponent)
