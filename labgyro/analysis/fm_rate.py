"""The rate from a tracked mode's frequency (frequency-modulated readout), and its calibration.

A travelling wave of the n = 2 mode on a ring turning at Omega has the natural frequency
omega(Omega) = sqrt(kappa1 + (kappa2 + gamma^2) Omega^2) -+ gamma Omega (rad/s; the
theory of :mod:`labgyro.ring.modal`), so the frequency a loop tracks moves linearly with
rate, by gamma / (2 pi) Hz per rad/s, with a curvature (kappa2 + gamma^2) / (2 omega_0)
that the next term (of order Omega^4 / omega_0^3) leaves a quadratic fit exact to a few
ppm of the span on the macro ring. The calibration is therefore the least-squares
polynomial f = c0 + c1 Omega + c2 Omega^2 through (rate, tracked frequency) pairs: a
line from 2 distinct rates, a quadratic from 3 or more (:func:`fm_calibration`). The
rate read from a frequency inverts it (:meth:`FmCalibration.rate`).

c1 < 0 means the tracked wave's frequency falls with rate: the lower mode at positive
rates (:attr:`FmCalibration.side`).

A calibration fitted to the same points it is then applied to reproduces them within
its residuals; :func:`cross_validated_rates` gives the honest figure, each point read
with the calibration fitted to the others.
"""

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from labgyro.analysis.series import finite_array
from labgyro.errors import InputError
from labgyro.validation import require_finite

#: Fewest distinct rates of a calibration (a line).
MIN_RATES = 2
#: Distinct rates from which the calibration is a quadratic.
QUADRATIC_RATES = 3


@dataclass(frozen=True, eq=False)
class FmCalibration:
    """f = c0 + c1 Omega + c2 Omega^2 (Hz, Omega in rad/s), and how well it fits.

    Attributes:
        coefficients: (c0 Hz, c1 Hz per rad/s, c2 Hz per (rad/s)^2); c2 = 0 for a line.
        residuals_hz: the points' frequencies less the fit, Hz (input order).
        rates_rad_s: the rates it was fitted to, rad/s.
    """

    coefficients: tuple[float, float, float]
    residuals_hz: npt.NDArray[np.float64]
    rates_rad_s: npt.NDArray[np.float64]

    @property
    def order(self) -> int:
        """1 for a line, 2 for a quadratic."""
        return 2 if self.coefficients[2] != 0.0 else 1

    @property
    def zero_rate_frequency_hz(self) -> float:
        """c0, the tracked frequency at rest, Hz."""
        return self.coefficients[0]

    @property
    def scale_factor_hz_per_rad_s(self) -> float:
        """c1, the frequency's slope at zero rate, Hz per rad/s."""
        return self.coefficients[1]

    @property
    def side(self) -> str:
        """``lower`` when the frequency falls with rate (c1 < 0), else ``upper``."""
        return "lower" if self.coefficients[1] < 0.0 else "upper"

    def frequency(self, rate_rad_s: npt.ArrayLike) -> npt.NDArray[np.float64]:
        """The calibrated frequency at ``rate_rad_s``, Hz."""
        c0, c1, c2 = self.coefficients
        rate = np.asarray(rate_rad_s, dtype=float)
        return c0 + rate * (c1 + c2 * rate)

    def rate(self, frequency_hz: float) -> float:
        """The rate whose calibrated frequency is ``frequency_hz``, rad/s.

        The root of the quadratic nearest the line's reading (f - c0) / c1; nan when the
        frequency lies beyond the quadratic's turning point (no real root).
        """
        frequency_hz = require_finite("tracked frequency", frequency_hz, "Hz")
        c0, c1, c2 = self.coefficients
        linear = (frequency_hz - c0) / c1
        if c2 == 0.0:
            return linear
        discriminant = c1 * c1 + 4.0 * c2 * (frequency_hz - c0)
        if discriminant < 0.0:
            return math.nan
        # the root that tends to the linear one as c2 -> 0, without cancellation
        return 2.0 * (frequency_hz - c0) / (c1 + math.copysign(math.sqrt(discriminant), c1))


def fm_calibration(rates_rad_s: npt.ArrayLike, frequencies_hz: npt.ArrayLike) -> FmCalibration:
    """The least-squares calibration through (rate rad/s, tracked frequency Hz) pairs.

    A line from 2 distinct rates, a quadratic from 3 or more. Raises InputError for
    arrays of other lengths, non-finite values, fewer than 2 distinct rates, or a
    frequency that does not move with rate (c1 = 0).
    """
    rates = finite_array(rates_rad_s, "rates", minimum=MIN_RATES, item="value")
    frequencies = finite_array(frequencies_hz, "tracked frequencies", minimum=1, item="value")
    if rates.shape != frequencies.shape:
        raise InputError(
            f"{rates.size} rates and {frequencies.size} frequencies must have the same length"
        )
    distinct = np.unique(rates).size
    if distinct < MIN_RATES:
        raise InputError(
            f"a calibration needs at least {MIN_RATES} distinct rates; all {rates.size} are "
            f"{float(rates[0])!r} rad/s"
        )
    order = 2 if distinct >= QUADRATIC_RATES else 1
    scale = float(np.max(np.abs(rates)))
    fitted = np.polynomial.polynomial.polyfit(rates / scale, frequencies, order)
    coefficients = [float(c) / scale**k for k, c in enumerate(fitted)] + [0.0] * (2 - order)
    c0, c1, c2 = coefficients
    if c1 == 0.0:
        raise InputError("the tracked frequency does not change with rate (slope 0)")
    calibration = FmCalibration((c0, c1, c2), np.zeros(0), rates)
    residuals = frequencies - calibration.frequency(rates)
    return FmCalibration((c0, c1, c2), residuals, rates)


def cross_validated_rates(
    rates_rad_s: npt.ArrayLike, frequencies_hz: npt.ArrayLike
) -> npt.NDArray[np.float64]:
    """Each point's rate read with the calibration fitted to the other points, rad/s.

    nan where the others hold fewer than 2 distinct rates.
    """
    rates = finite_array(rates_rad_s, "rates", minimum=1, item="value")
    frequencies = finite_array(frequencies_hz, "tracked frequencies", minimum=1, item="value")
    if rates.shape != frequencies.shape:
        raise InputError(
            f"{rates.size} rates and {frequencies.size} frequencies must have the same length"
        )
    read = np.full(rates.size, math.nan)
    for k in range(rates.size):
        others = np.arange(rates.size) != k
        if np.unique(rates[others]).size >= MIN_RATES:
            read[k] = fm_calibration(rates[others], frequencies[others]).rate(frequencies[k])
    return read
