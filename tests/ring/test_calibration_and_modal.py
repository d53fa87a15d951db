"""Support calibration to the measured frequency, modal forcing and bad-input checks."""

import dataclasses
import math

import numpy as np
import pytest

from labgyro.errors import InputError
from labgyro.ring import (
    MACRO_MEASURED_FREQUENCY_HZ,
    SupportStiffness,
    calibrate_radial_support,
    drive_resonance,
    modal_force,
    modal_system,
    preset,
    ring_constants,
)


def test_macro_ring_calibrated_to_the_measured_10_4_hz_keeps_its_geometry():
    free = preset("macro")
    calibrated = calibrate_radial_support(free, MACRO_MEASURED_FREQUENCY_HZ)
    frequency = ring_constants(calibrated).stationary_frequency / (2 * math.pi)
    assert frequency == pytest.approx(10.4, rel=1e-12)
    assert calibrated.supports.radial > 0
    assert dataclasses.replace(calibrated, supports=SupportStiffness()) == free


def test_calibration_replaces_an_earlier_radial_support():
    once = calibrate_radial_support(preset("macro"), 10.4)
    twice = calibrate_radial_support(once, 10.4)
    assert twice.supports.radial == pytest.approx(once.supports.radial, rel=1e-12)


def test_calibration_below_the_free_ring_is_refused_with_both_frequencies():
    with pytest.raises(InputError, match=r"5 Hz is below the 7.52\d* Hz"):
        calibrate_radial_support(preset("macro"), 5.0)


@pytest.mark.parametrize("bad", [0.0, -10.4, math.nan, math.inf])
def test_calibration_frequency_must_be_positive_and_finite(bad):
    with pytest.raises(InputError, match="calibration frequency"):
        calibrate_radial_support(preset("macro"), bad)


def test_modal_force_is_the_virtual_work_of_a_radial_point_force():
    """F . dq m_q = P du_r(angle) for any virtual displacement dq."""
    geometry = preset("macro")
    force, angle, dq = 0.3, 0.7, np.array([2e-6, -5e-6])
    generalized = modal_force(geometry, force, angle) * geometry.modal_mass
    du_r = dq[0] * math.cos(2 * angle) + dq[1] * math.sin(2 * angle)
    assert generalized @ dq == pytest.approx(force * du_r, rel=1e-14)


def test_two_magnets_on_a_diameter_drive_only_the_first_configuration():
    geometry = preset("macro")
    total = modal_force(geometry, 1.0, 0.0) + modal_force(geometry, 1.0, math.pi)
    np.testing.assert_allclose(total, [2.0 / geometry.modal_mass, 0.0], rtol=1e-14, atol=1e-12)


@pytest.mark.parametrize(
    "options, message",
    [
        ({"damping_ratio": -0.01}, "damping ratio -0.01 must be >= 0"),
        ({"damping_ratio": math.nan}, "damping ratio nan must be a finite number"),
        ({"rate": math.inf}, "table rate inf rad/s must be a finite number"),
        ({"rate_derivative": math.nan}, "rate derivative nan rad/s^2"),
        ({"mass_matrix": np.array([[1.0, 0.2], [0.0, 1.0]])}, "must be symmetric"),
        ({"mass_matrix": np.array([[1.0, 2.0], [2.0, 1.0]])}, "must be positive definite"),
        ({"mass_matrix": np.eye(3)}, "finite 2 x 2"),
    ],
)
def test_bad_modal_system_input_is_named(options, message):
    with pytest.raises(InputError, match=message.replace("^", r"\^")):
        modal_system(ring_constants(preset("mems")), **options)


def test_drive_resonance_needs_damping():
    with pytest.raises(InputError, match="damping ratio > 0"):
        drive_resonance(modal_system(ring_constants(preset("mems"))))
