"""Mean period from the power spectrum; delay embedding."""

import math

import numpy as np
import pytest

from labgyro.analysis import delay_embedding, mean_period, mutual_information_delay
from labgyro.errors import InputError


@pytest.mark.parametrize(("frequency", "rate"), [(10.4, 5200.0), (3.0, 100.0), (1234.5, 44100.0)])
def test_mean_period_of_a_sine_is_its_period(frequency, rate):
    """The record holds a non-whole number of periods, so the window must contain leakage."""
    t = np.arange(round(37.37 * rate / frequency)) / rate
    result = mean_period(np.cos(2 * math.pi * frequency * t + 1.0), rate)
    assert result.seconds == pytest.approx(1.0 / frequency, rel=0.01)
    assert result.samples == pytest.approx(rate / frequency, rel=0.01)


def test_mean_period_of_white_noise_is_four_samples():
    """A flat spectrum on (0, fs/2] has mean frequency fs/4."""
    x = np.random.default_rng(5).standard_normal(100_000)
    result = mean_period(x, 2000.0)
    assert result.samples == pytest.approx(4.0, rel=0.02)
    assert result.seconds == pytest.approx(2e-3, rel=0.02)


@pytest.mark.parametrize("rate", [0.0, -1.0, math.nan, math.inf, "fast"])
def test_sampling_rate_must_be_finite_and_positive(rate):
    with pytest.raises(InputError, match=r"sampling rate .* Hz must be"):
        mean_period(np.arange(10.0), rate)


def test_embedding_rows_are_delayed_copies():
    x = np.arange(10.0) ** 2
    embedded = delay_embedding(x, dimension=3, delay=2)
    expected = np.array([[x[i], x[i + 2], x[i + 4]] for i in range(6)])
    np.testing.assert_array_equal(embedded, expected)


def test_embedding_of_the_thesis_dimension_and_its_length():
    x = np.random.default_rng(6).standard_normal(1000)
    embedded = delay_embedding(x, delay=7)
    assert embedded.shape == (1000 - 4 * 7, 5)
    np.testing.assert_array_equal(embedded[:, 4], x[28:])


def test_embedding_delay_defaults_to_the_mutual_information_minimum():
    x = np.sin(2 * math.pi * np.arange(20000) / 400.0)
    delay = mutual_information_delay(x)
    embedded = delay_embedding(x, dimension=2)
    assert 85 <= delay <= 115  # a quarter period, within the estimate's 15 %
    np.testing.assert_array_equal(embedded[:, 1], x[delay:])


def test_a_series_too_short_to_embed_says_how_many_samples_are_needed():
    with pytest.raises(
        InputError, match=r"12 samples is too short to embed: .* at least 13 samples"
    ):
        delay_embedding(np.arange(12.0), dimension=5, delay=3)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"dimension": 0, "delay": 1}, "embedding dimension 0 must be >= 1"),
        ({"dimension": True, "delay": 1}, "embedding dimension True must be an integer"),
        ({"dimension": 2, "delay": 0}, "embedding delay 0 must be >= 1"),
        ({"dimension": 2, "delay": 1.5}, "embedding delay 1.5 must be an integer"),
    ],
)
def test_bad_dimension_or_delay_is_refused(kwargs, message):
    with pytest.raises(InputError, match=message):
        delay_embedding(np.arange(50.0), **kwargs)


@pytest.mark.parametrize(
    ("series", "message"),
    [
        (np.full(100, 2.5), r"series is constant \(2.5\)"),
        (np.r_[np.arange(50.0), math.nan, np.arange(50.0)], "sample 50 is nan"),
        (np.r_[np.arange(50.0), -math.inf], "sample 50 is -inf"),
        (np.ones((10, 10)), r"one-dimensional, got shape \(10, 10\)"),
        (["a", "b", "c"], "array of real numbers"),
        ([1.0], "1 samples is too short: at least 2 needed"),
    ],
)
def test_bad_series_are_refused_by_every_analysis(series, message):
    for analysis in (
        lambda x: delay_embedding(x, dimension=2, delay=1),
        lambda x: mean_period(x, 1.0),
        mutual_information_delay,
    ):
        with pytest.raises(InputError, match=message.replace("2 needed", r"\d needed")):
            analysis(series)
