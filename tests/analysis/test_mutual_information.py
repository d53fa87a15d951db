"""Average mutual information and its first minimum, the embedding delay."""

import math

import numpy as np
import pytest

from labgyro.analysis import average_mutual_information, mutual_information_delay
from labgyro.analysis.mutual_information import first_local_minimum
from labgyro.errors import InputError


def sine(samples_per_period: float, periods: float) -> np.ndarray:
    n = np.arange(round(samples_per_period * periods))
    return np.sin(2.0 * math.pi * n / samples_per_period + 0.3)


@pytest.mark.parametrize("periods", [20, 50.5])
@pytest.mark.parametrize("phase", [0.0, 0.3, 1.0])
@pytest.mark.parametrize("samples_per_period", [250, 500, 1000])
def test_first_minimum_of_a_sine_is_a_quarter_period(samples_per_period, phase, periods):
    """x(t) and x(t + T/4) are sine and cosine: the least shared information.

    The histogram estimate is flat near T/4 (see the module text), hence 15 %.
    """
    n = np.arange(round(samples_per_period * periods))
    x = np.sin(2.0 * math.pi * n / samples_per_period + phase)
    assert mutual_information_delay(x) == pytest.approx(samples_per_period / 4, rel=0.15)


@pytest.mark.parametrize("samples_per_period", [40, 100])
def test_first_minimum_of_a_coarsely_sampled_sine_is_near_a_quarter_period(samples_per_period):
    delay = mutual_information_delay(sine(samples_per_period, 60.3))
    assert delay == pytest.approx(samples_per_period / 4, rel=0.35)


def test_the_default_search_reaches_a_quarter_period_at_the_thesis_sampling():
    """About 500 samples a period (MODEL-NOTES 4.5): the thesis's 20 default lags would not do."""
    x = sine(500, 20)
    assert mutual_information_delay(x) == pytest.approx(125, rel=0.1)
    with pytest.raises(InputError, match=r"no local minimum within lags 0 \.\. 20 samples"):
        mutual_information_delay(x, max_lag=20)


def test_information_at_lag_zero_is_the_entropy_of_the_histogram():
    rng = np.random.default_rng(3)
    x = rng.standard_normal(4000)
    result = average_mutual_information(x, 3, bins=8, grids=1)
    counts, _ = np.histogram(x, bins=8)
    p = counts[counts > 0] / x.size
    assert result.bits[0] == pytest.approx(-np.sum(p * np.log2(p)), rel=1e-12)
    assert result.bins == 8
    np.testing.assert_array_equal(result.lags, [0, 1, 2, 3])


def test_independent_samples_share_almost_no_information():
    x = np.random.default_rng(4).uniform(size=20000)
    plain = average_mutual_information(x, 5, bins=4, grids=1).bits
    assert plain[0] == pytest.approx(2.0, abs=1e-3)  # four equally likely bins
    # The bias of the estimate is about (cells - 1)^2 / (2 n ln 2): 6e-4 bits for 5 cells.
    assert np.all(plain[1:] < 2e-3)
    assert np.all(average_mutual_information(x, 5, bins=4).bits[1:] < 2e-3)


def test_information_of_a_bijection_is_not_lost_to_an_affine_change():
    x = sine(37, 10)
    first = average_mutual_information(x, 20).bits
    np.testing.assert_allclose(average_mutual_information(-3.0 * x + 7.0, 20).bits, first)


@pytest.mark.parametrize(
    ("values", "expected"),
    [
        ([3, 2, 1, 2], 2),
        ([3, 2, 2, 2, 5], 1),  # a flat bottom counts once, at its first index
        ([3, 2, 2, 1, 5], 3),  # a flat step on the way down is no minimum
        ([1, 2, 3], None),
        ([3, 2, 1], None),  # the last value may still fall further
        ([2, 2, 2], None),
    ],
)
def test_first_local_minimum(values, expected):
    assert first_local_minimum(np.array(values, dtype=float)) == expected


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"max_lag": -1}, r"maximum lag -1 must be in \[0, 49\]"),
        ({"max_lag": 50}, r"maximum lag 50 must be in \[0, 49\]"),
        ({"max_lag": 2.5}, "maximum lag 2.5 must be an integer"),
        ({"max_lag": 3, "bins": 1}, "number of bins 1 must be >= 2"),
        ({"max_lag": 3, "grids": 0}, "number of histogram grids 0 must be >= 1"),
    ],
)
def test_bad_lags_and_bins_are_refused(kwargs, message):
    with pytest.raises(InputError, match=message):
        average_mutual_information(sine(10, 10), **kwargs)


def test_the_delay_search_needs_three_lags():
    with pytest.raises(InputError, match=r"maximum lag 1 must be in \[2, 49\]"):
        mutual_information_delay(sine(10, 10), max_lag=1)
