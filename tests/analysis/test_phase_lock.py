"""The loop's measurements against signals and the ring's receptance with known answers."""

import math

import numpy as np
import pytest

from labgyro.analysis.phase_lock import (
    MAX_AMPLITUDE_ERROR,
    MAX_DETUNING,
    Gains,
    LockState,
    amplitude_error,
    detuning,
    lock_states,
    natural_frequency,
    phase_error,
    pi_step,
    travelling_wave,
    window_response,
)
from labgyro.errors import InputError
from labgyro.ring.calibration import calibrate_radial_support
from labgyro.ring.constants import ring_constants
from labgyro.ring.geometry import preset
from labgyro.ring.modal import modal_system, natural_frequencies

RATE_HZ = 1000.0
QUARTER = math.pi / 2.0


def test_each_probe_comes_back_with_its_amplitude_and_phase_against_the_reference():
    """probe_i = A_i cos(theta + psi_i) against the reference R cos(theta) + c: H_i =
    (A_i / R) exp(j psi_i), whatever R, c, the start phase or the fraction of a cycle."""
    t = np.arange(781) / RATE_HZ  # 8.1 cycles of 10.37 Hz
    theta = 2 * math.pi * 10.37 * t + 0.9
    excitation = 0.35 * np.cos(theta) + 0.02
    probes = np.column_stack([2e-5 * np.cos(theta - 1.2), 3e-6 * np.cos(theta + 2.5) + 1e-4])
    found = window_response(probes, excitation, RATE_HZ)
    assert found.reference.frequency_hz == pytest.approx(10.37, rel=1e-9)
    np.testing.assert_allclose(np.angle(found.responses), [-1.2, 2.5], atol=1e-9)
    np.testing.assert_allclose(found.amplitudes, [2e-5, 3e-6], rtol=1e-9)
    np.testing.assert_allclose(np.abs(found.responses), [2e-5 / 0.35, 3e-6 / 0.35], rtol=1e-9)
    assert np.all(found.residual_rms < 1e-15)


def test_a_probe_of_another_length_is_refused():
    with pytest.raises(InputError, match="one row per excitation sample"):
        window_response(np.zeros((10, 2)), np.cos(np.arange(11) * 0.3), RATE_HZ)


def _ring(rate):
    """The simulated rig's ring (macro preset at 10.4 Hz), zeta 0.005, at ``rate`` rad/s."""
    constants = ring_constants(calibrate_radial_support(preset("macro"), 10.4))
    rest = natural_frequencies(modal_system(constants))
    system = modal_system(constants, rate=rate, damping_ratio=0.005, damping_frequencies=rest)
    return system, natural_frequencies(system)


@pytest.mark.parametrize("rate_deg_s", [90.0, 180.0, 360.0])
def test_one_travelling_wave_is_at_minus_90_deg_at_its_natural_frequency(rate_deg_s):
    """The receptance of labgyro.ring (drive on q1; the anti-nodal probe reads q1, the nodal
    one q2): antinode + j node is at -90 deg exactly at the lower natural frequency, and
    antinode - j node at the upper; the anti-nodal probe alone is not."""
    system, (lower, upper) = _ring(math.radians(rate_deg_s))
    for omega, sign in ((lower, 1), (upper, -1)):
        h = system.receptance(omega)
        wave = travelling_wave(h[0, 0], h[1, 0], sign)
        assert phase_error(wave, -QUARTER) == pytest.approx(0.0, abs=1e-9)
        assert abs(phase_error(complex(h[0, 0]), -QUARTER)) > 0.03  # the other wave's share


def test_the_natural_frequency_is_read_from_a_drive_off_resonance():
    """f + zeta f tan(e) from a drive 10 and 40 mHz below the lower mode at 90 deg/s."""
    system, (lower, _) = _ring(math.radians(90.0))
    for offset_hz in (0.01, 0.04):
        f = lower / (2 * math.pi) - offset_hz
        h = system.receptance(2 * math.pi * f)
        error = phase_error(travelling_wave(h[0, 0], h[1, 0], 1), -QUARTER)
        assert error > 0.0  # below the mode: it lags less than 90 deg
        estimate = natural_frequency(f, error, 0.005)
        assert estimate == pytest.approx(lower / (2 * math.pi), abs=0.02 * offset_hz)


def test_the_anti_nodal_probe_alone_is_the_wave_sign_zero():
    assert travelling_wave(1 + 2j, 5j, 0) == 1 + 2j
    assert travelling_wave(1 + 2j, 5j, 1) == pytest.approx((1 + 2j - 5) / 2)
    with pytest.raises(InputError, match="sign 2"):
        travelling_wave(1, 1, 2)


@pytest.mark.parametrize(
    ("angle", "resonance", "expected"),
    [
        (-QUARTER, -QUARTER, 0.0),
        (-QUARTER + 0.2, -QUARTER, 0.2),
        (math.pi - 0.1, -QUARTER, -QUARTER - 0.1),  # 3 pi / 2 - 0.1 wraps
        (0.3, 0.3 - math.pi + 0.05, math.pi - 0.05),
    ],
)
def test_the_phase_error_is_wrapped(angle, resonance, expected):
    error = phase_error(np.exp(1j * angle), resonance)
    assert math.remainder(error - expected, 2 * math.pi) == pytest.approx(0.0, abs=1e-12)
    assert -math.pi < error <= math.pi


def test_detuning_and_amplitude_error_are_clipped():
    assert detuning(0.1) == pytest.approx(math.tan(0.1))
    assert detuning(1.5) == MAX_DETUNING and detuning(-3.0) == -MAX_DETUNING
    assert amplitude_error(5.0, 10.0) == pytest.approx(math.log(2.0))
    assert amplitude_error(0.0, 10.0) == MAX_AMPLITUDE_ERROR
    assert amplitude_error(100.0, 10.0) == -MAX_AMPLITUDE_ERROR


def test_the_pi_step_is_the_velocity_form():
    gains = Gains(0.5, 0.4)
    assert pi_step(0.3, 0.1, gains) == pytest.approx(0.5 * 0.2 + 0.4 * 0.3)
    with pytest.raises(InputError, match="integral gain 0"):
        Gains(0.5, 0.0)
    with pytest.raises(InputError, match="proportional gain -1"):
        Gains(-1.0, 0.4)


def test_lock_is_n_updates_in_the_band_and_lost_beyond_twice_it_or_n_out():
    a, locked, lost = LockState.ACQUIRING, LockState.LOCKED, LockState.LOST
    band = 0.01
    # in, in, out (resets), in x3 -> locked at the 6th; 0.015 once stays; 0.025 loses it
    errors = [0.005, -0.009, 0.02, 0.001, 0.002, -0.003, 0.015, 0.025, 0.0, 0.0, 0.0]
    expected = [a, a, a, a, a, locked, locked, lost, lost, lost, locked]
    assert lock_states(errors, band, 3) == expected
    # beyond the band (not twice it) for 2 updates in a row also loses it (count 2)
    errors = [0.0, 0.0, 0.015, 0.015, 0.0, 0.0]
    assert lock_states(errors, band, 2) == [a, locked, locked, lost, lost, locked]
    assert lock_states([], band, 2) == []
    with pytest.raises(InputError, match="lock count 0"):
        lock_states([0.0], band, 0)
