"""The FM rate calibration against exact polynomials and the ring model's frequencies."""

import math

import numpy as np
import pytest

from labgyro.analysis.fm_rate import cross_validated_rates, fm_calibration
from labgyro.errors import InputError
from labgyro.ring.calibration import calibrate_radial_support
from labgyro.ring.constants import ring_constants
from labgyro.ring.geometry import preset
from labgyro.ring.modal import modal_system, natural_frequencies


def test_an_exact_quadratic_is_recovered_and_inverted():
    c0, c1, c2 = 10.4, -0.127, 0.000586
    rates = np.radians([0.0, 90.0, 180.0, 360.0])
    calibration = fm_calibration(rates, c0 + c1 * rates + c2 * rates**2)
    np.testing.assert_allclose(calibration.coefficients, (c0, c1, c2), rtol=1e-9)
    assert calibration.order == 2 and calibration.side == "lower"
    assert np.max(np.abs(calibration.residuals_hz)) < 1e-12
    for rate in np.radians([-200.0, 45.0, 270.0, 500.0]):
        assert calibration.rate(c0 + c1 * rate + c2 * rate**2) == pytest.approx(rate, abs=1e-9)


def test_two_rates_make_a_line():
    calibration = fm_calibration([0.0, 1.0], [10.0, 10.2])
    assert calibration.order == 1 and calibration.side == "upper"
    assert calibration.coefficients == pytest.approx((10.0, 0.2, 0.0))
    assert calibration.rate(10.1) == pytest.approx(0.5)


def test_a_frequency_beyond_the_turning_point_reads_nan():
    calibration = fm_calibration([0.0, 1.0, 2.0], [10.0, 9.0, 9.0])  # turns at 1.5 rad/s
    assert math.isnan(calibration.rate(8.0))


def test_the_ring_models_frequencies_are_read_back_within_hundredths_of_a_deg_s():
    """The macro ring's lower natural frequency (labgyro.ring) at 0, 90, 180 and 360 deg/s
    calibrates a quadratic that reads 45, 135 and 270 deg/s back: the curvature is the
    only term beyond the line that matters (the next is of order Omega^4)."""
    constants = ring_constants(calibrate_radial_support(preset("macro"), 10.4))

    def lower_hz(rate_deg_s):
        system = modal_system(constants, rate=math.radians(rate_deg_s))
        return natural_frequencies(system).omega1 / (2 * math.pi)

    rates = [0.0, 90.0, 180.0, 360.0]
    calibration = fm_calibration(np.radians(rates), [lower_hz(r) for r in rates])
    for rate in (45.0, 135.0, 270.0):
        read = math.degrees(calibration.rate(lower_hz(rate)))
        assert read == pytest.approx(rate, abs=0.02)
    line = fm_calibration(np.radians([0.0, 90.0]), [lower_hz(0.0), lower_hz(90.0)])
    assert abs(math.degrees(line.rate(lower_hz(360.0))) - 360.0) > 3.6  # a line misses 1 %


def test_each_point_is_cross_validated_with_the_others():
    rates = np.array([0.0, 1.0, 2.0, 3.0])
    frequencies = 10.0 - 0.1 * rates + 0.01 * rates**2
    np.testing.assert_allclose(cross_validated_rates(rates, frequencies), rates, atol=1e-9)
    noisy = frequencies + np.array([0.0, 0.0, 0.003, 0.0])
    read = cross_validated_rates(rates, noisy)
    own = fm_calibration(rates, noisy)
    assert abs(read[2] - 2.0) > abs(own.rate(noisy[2]) - 2.0)  # honest: larger than in-sample
    assert np.isnan(cross_validated_rates([0.0, 1.0], [10.0, 10.1])).all()


@pytest.mark.parametrize(
    ("rates", "frequencies", "match"),
    [
        ([1.0, 1.0], [10.0, 10.1], "at least 2 distinct rates"),
        ([0.0, 1.0], [10.0], "same length"),
        ([0.0, math.nan], [10.0, 10.1], "rates value 1 is nan"),
        ([0.0, 1.0], [10.0, 10.0], "does not change with rate"),
    ],
)
def test_bad_calibrations_are_refused(rates, frequencies, match):
    with pytest.raises(InputError, match=match):
        fm_calibration(rates, frequencies)
