"""Cross-spectrum and resonance peak against a driven damped oscillator with a known resonance."""

import math

import numpy as np
import pytest

from labgyro.analysis.spectra import band_pass, cross_spectrum
from labgyro.errors import InputError

RATE = 500.0  # Hz
NATURAL_HZ, ZETA = 37.3, 0.005


def driven_oscillator(duration: float, seed: int = 1) -> tuple[np.ndarray, np.ndarray]:
    """White-noise force f and the steady periodic response x of x'' + 2 zeta w0 x' + w0^2 x = f.

    Solved exactly in the frequency domain (the record is one period of a periodic
    force): X(w) = F(w) / (w0^2 - w^2 + 2 i zeta w0 w).
    """
    count = round(duration * RATE)
    force = np.random.default_rng(seed).standard_normal(count)
    w = 2 * math.pi * np.fft.rfftfreq(count, 1 / RATE)
    w0 = 2 * math.pi * NATURAL_HZ
    response = np.fft.irfft(np.fft.rfft(force) / (w0**2 - w**2 + 2j * ZETA * w0 * w), count)
    return force, response


#: Where |X / F| peaks: the displacement resonance w0 sqrt(1 - 2 zeta^2).
RESONANCE_HZ = NATURAL_HZ * math.sqrt(1 - 2 * ZETA**2)


def test_the_peak_is_the_oscillators_resonance_within_the_resolution():
    force, response = driven_oscillator(2000.0)
    spectrum = cross_spectrum(force, response, RATE, segment_samples=4096)
    assert spectrum.resolution_hz == RATE / 4096
    assert abs(spectrum.peak_frequency_hz - RESONANCE_HZ) <= spectrum.resolution_hz
    assert spectrum.frequency_hz[1] == spectrum.resolution_hz
    assert spectrum.magnitude.shape == spectrum.frequency_hz.shape == (2049,)


def test_the_band_keeps_a_strong_out_of_band_line_from_being_taken_for_the_resonance():
    force, response = driven_oscillator(2000.0)
    t = np.arange(force.size) / RATE
    hum = 50.0 * np.sin(2 * math.pi * 5.0 * t)
    unfiltered = cross_spectrum(force + hum, response + hum, RATE, segment_samples=4096)
    assert abs(unfiltered.peak_frequency_hz - 5.0) <= unfiltered.resolution_hz
    filtered = cross_spectrum(
        force + hum, response + hum, RATE, segment_samples=4096, band_hz=(20.0, 60.0)
    )
    assert abs(filtered.peak_frequency_hz - RESONANCE_HZ) <= filtered.resolution_hz


def test_band_pass_keeps_the_band_and_removes_what_is_outside():
    t = np.arange(20_000) / RATE
    inside, outside = np.sin(2 * math.pi * 37.0 * t), np.sin(2 * math.pi * 5.0 * t)
    filtered = band_pass(inside + outside, RATE, (20.0, 60.0), order=4)
    middle = slice(2000, -2000)  # away from the ends, where the zero-phase filter starts up
    assert np.max(np.abs(filtered[middle] - inside[middle])) < 0.02
    assert np.max(np.abs(band_pass(outside, RATE, (20.0, 60.0))[middle])) < 1e-3


def test_the_default_segment_is_the_largest_power_of_two_up_to_a_quarter_record():
    force, response = driven_oscillator(100.0)  # 50 000 samples
    assert cross_spectrum(force, response, RATE).segment_samples == 8192


@pytest.mark.parametrize(
    ("arguments", "message"),
    [
        ({"band_hz": (60.0, 20.0)}, r"band \(60, 20\) Hz must satisfy 0 < low < high < 250 Hz"),
        ({"band_hz": (20.0, 300.0)}, r"< 250 Hz \(half the sample rate\)"),
        ({"band_hz": (20.0,)}, "must be two frequencies"),
        ({"segment_samples": 4}, "segment length 4 samples must be an integer from 8"),
        ({"filter_order": 0, "band_hz": (20.0, 60.0)}, "filter order 0 must be an integer >= 1"),
        ({"band_hz": (30.0, 30.1), "segment_samples": 8}, "no frequency of the estimate"),
    ],
)
def test_bad_settings_name_the_value_and_the_limit(arguments, message):
    force, response = driven_oscillator(10.0)
    with pytest.raises(InputError, match=message):
        cross_spectrum(force, response, RATE, **arguments)


def test_records_must_match_and_be_long_enough():
    with pytest.raises(InputError, match="must be 1-D arrays of the same length"):
        cross_spectrum(np.zeros(100), np.zeros(99), RATE)
    with pytest.raises(InputError, match="a record of 31 samples is too short"):
        cross_spectrum(np.zeros(31), np.zeros(31), RATE)
    with pytest.raises(InputError, match=r"sample rate -1\.0 Hz must be > 0"):
        cross_spectrum(np.zeros(100), np.zeros(100), -1.0)
