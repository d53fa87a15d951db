"""One update of a resonance-tracking loop: the mode's response, its errors, the PI step, lock.

Each update takes a window of whole drive cycles of the probes and the excitation
channel. :func:`window_response` fits the reference sine to the excitation channel
(:func:`labgyro.analysis.demodulation.fit_reference`) and each probe's sine at that
frequency by least squares, and returns each probe's complex response relative to the
reference: signal = Re(H R e^(j theta)) for the reference R cos theta, so arg H is the
probe's phase (negative: it lags) and |H| its amplitude per unit reference amplitude.

The tracked mode. On a rotating ring the two configurations q1 (seen by the anti-nodal
probe) and q2 (the nodal probe, 45 deg away for n = 2) are coupled by the Coriolis term
G = 2 gamma Omega [[0, -1], [1, 0]]; with equal damping and stiffness the modes are the
travelling waves (1, +-j), and a drive on q1 excites both, half each. A standing-wave
probe sees both: at 90 deg/s on the simulated ring the anti-nodal probe's phase is -90
deg 6 mHz away from either natural frequency. The combination
``antinode + sign j node`` (:func:`travelling_wave`) sees one wave only, whose phase is a
single mode's: exactly -90 deg at its undamped natural frequency. ``sign`` 0 is the
anti-nodal probe alone (a ring at rest, or a rig without a nodal probe).

Errors. The phase error e = phase - resonance phase (rad, wrapped to (-pi, pi]) is
positive when the drive is below the mode (it lags less than at resonance). For a
single mode tan e = (f_n^2 - f^2) / (2 zeta f_n f), so f_n ~ f + zeta f tan e
(:func:`natural_frequency`), and the loop's measurement is the detuning in
half-bandwidths :func:`detuning` = tan e, clipped. The amplitude error is
ln(set point / amplitude), in nepers, clipped (:func:`amplitude_error`). Both enter the
same velocity-form PI (:func:`pi_step`; its model and defaults: :mod:`labgyro.analysis.loop_model`).
"""

import math
from dataclasses import dataclass
from enum import StrEnum

import numpy as np
import numpy.typing as npt

from labgyro.analysis.demodulation import ReferenceFit, fit_reference
from labgyro.analysis.series import finite_array
from labgyro.errors import InputError
from labgyro.validation import require_finite, require_positive

#: Largest detuning the phase loop acts on, in half-bandwidths (tan of the phase error
#: clipped here): beyond it a single window's phase says "far off" more than "how far".
MAX_DETUNING = 3.0
#: Largest amplitude error the amplitude loop acts on, nepers (a factor e).
MAX_AMPLITUDE_ERROR = 1.0


class LockState(StrEnum):
    """Where a loop stands: acquiring (not yet locked), locked, or lost (was locked)."""

    ACQUIRING = "acquiring"
    LOCKED = "locked"
    LOST = "lost"


@dataclass(frozen=True, eq=False)
class WindowResponse:
    """The probes' responses over one window, relative to the excitation reference.

    Attributes:
        reference: the sine fitted to the excitation channel (frequency, amplitude, phase).
        responses: complex H of each probe (the columns given), probe unit per reference
            unit: probe = Re(H R exp(j theta)).
        residual_rms: rms of each probe's samples less its fitted sine, probe unit.
    """

    reference: ReferenceFit
    responses: npt.NDArray[np.complex128]
    residual_rms: npt.NDArray[np.float64]

    @property
    def amplitudes(self) -> npt.NDArray[np.float64]:
        """Each probe's sine amplitude (peak), probe unit."""
        return np.abs(self.responses) * self.reference.amplitude


def window_response(
    probes: npt.ArrayLike, excitation: npt.ArrayLike, rate_hz: float
) -> WindowResponse:
    """Each probe's complex response against the excitation over one window.

    ``probes``: (samples x probes) array (or one probe's 1-D array), calibrated values;
    ``excitation``: the reference channel's samples; both sampled at ``rate_hz`` Hz.
    The window should hold whole cycles (the fit does not need it, but the estimate is
    best then). Raises InputError as :func:`fit_reference` does, or for shapes that differ.
    """
    rate_hz = require_positive("sample rate", rate_hz, "Hz")
    reference = finite_array(excitation, "excitation")
    values = np.asarray(probes, dtype=float)
    if values.ndim == 1:
        values = values[:, None]
    if values.ndim != 2 or values.shape[0] != reference.size:
        raise InputError(
            f"probes of shape {values.shape} must have one row per excitation sample "
            f"({reference.size})"
        )
    if not np.isfinite(values).all():
        raise InputError("probe samples must be finite")
    fit = fit_reference(reference, rate_hz)
    theta = 2.0 * math.pi * fit.frequency_hz * np.arange(reference.size) / rate_hz + fit.phase_rad
    design = np.column_stack((np.cos(theta), np.sin(theta), np.ones_like(theta)))
    coefficients, *_ = np.linalg.lstsq(design, values, rcond=None)
    residual = values - design @ coefficients
    # a cos(theta) + b sin(theta) = Re((a - j b) exp(j theta))
    responses = (coefficients[0] - 1j * coefficients[1]) / fit.amplitude
    return WindowResponse(fit, responses, np.sqrt(np.mean(residual * residual, axis=0)))


def travelling_wave(antinode: complex, node: complex, sign: int) -> complex:
    """The response of one travelling wave, (antinode + sign j node) / 2 (sign -1, 0 or +1).

    With sign 0 it is the anti-nodal response itself (not halved).
    """
    if sign not in (-1, 0, 1):
        raise InputError(f"travelling-wave sign {sign!r} must be -1, 0 or +1")
    if sign == 0:
        return complex(antinode)
    return (complex(antinode) + sign * 1j * complex(node)) / 2.0


def phase_error(response: complex, resonance_phase_rad: float) -> float:
    """arg(response) - resonance phase, rad, wrapped to (-pi, pi]; > 0: drive below the mode."""
    require_finite("resonance phase", resonance_phase_rad, "rad")
    return -math.remainder(resonance_phase_rad - float(np.angle(response)), 2.0 * math.pi)


def detuning(error_rad: float) -> float:
    """The detuning the phase error ``error_rad`` stands for, in half-bandwidths: tan e,
    clipped to +-MAX_DETUNING (and the sign of e beyond +-90 deg)."""
    require_finite("phase error", error_rad, "rad")
    if abs(error_rad) >= math.atan(MAX_DETUNING):
        return math.copysign(MAX_DETUNING, error_rad)
    return math.tan(error_rad)


def natural_frequency(frequency_hz: float, error_rad: float, damping_ratio: float) -> float:
    """The mode's natural frequency from one window, Hz: f + zeta f tan e (single mode)."""
    frequency_hz = require_positive("drive frequency", frequency_hz, "Hz")
    damping_ratio = require_positive("damping ratio", damping_ratio)
    return frequency_hz + damping_ratio * frequency_hz * detuning(error_rad)


def amplitude_error(amplitude: float, set_point: float) -> float:
    """ln(set point / amplitude), nepers, clipped to +-MAX_AMPLITUDE_ERROR (> 0: too small)."""
    set_point = require_positive("amplitude set point", set_point)
    amplitude = require_finite("amplitude", amplitude)
    if amplitude <= set_point * math.exp(-MAX_AMPLITUDE_ERROR):
        return MAX_AMPLITUDE_ERROR
    return max(-MAX_AMPLITUDE_ERROR, math.log(set_point / amplitude))


@dataclass(frozen=True)
class Gains:
    """A velocity-form PI's gains, dimensionless per update (see loop_model)."""

    proportional: float
    integral: float

    def __post_init__(self) -> None:
        for label, value in (("proportional", self.proportional), ("integral", self.integral)):
            if not (math.isfinite(value) and value >= 0.0):
                raise InputError(f"{label} gain {value!r} must be finite and >= 0")
        if self.integral == 0.0:
            raise InputError("integral gain 0 leaves a steady error: it must be > 0")


def pi_step(error: float, previous_error: float, gains: Gains) -> float:
    """The PI's change of its output this update: Kp (e_k - e_(k-1)) + Ki e_k (model units)."""
    require_finite("error", error)
    require_finite("previous error", previous_error)
    return gains.proportional * (error - previous_error) + gains.integral * error


def lock_states(errors_rad: npt.ArrayLike, band_rad: float, count: int) -> list[LockState]:
    """The lock state after each update, from the phase errors so far (rad).

    Locked once ``count`` consecutive errors are within +-``band_rad``; lost (from locked)
    as soon as one error is beyond twice the band, or ``count`` consecutive ones beyond the
    band; a lost loop locks again as an acquiring one does.
    """
    errors = finite_array(errors_rad, "phase errors", minimum=0)
    band_rad = require_positive("lock band", band_rad, "rad")
    if not (isinstance(count, int) and count >= 1):
        raise InputError(f"lock count {count!r} must be an integer >= 1")
    states, state, inside, outside = [], LockState.ACQUIRING, 0, 0
    for error in np.abs(errors):
        inside, outside = (inside + 1, 0) if error <= band_rad else (0, outside + 1)
        if state is LockState.LOCKED:
            if error > 2.0 * band_rad or outside >= count:
                state, inside = LockState.LOST, 0
        elif inside >= count:
            state = LockState.LOCKED
        states.append(state)
    return states
