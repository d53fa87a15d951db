"""The sampled model of a resonance-tracking loop: its poles, margins and settling time.

Near a resonance the tracked mode's complex amplitude a(t) (in the frame of the drive)
obeys a' = (-sigma + j Delta) a + b V, sigma = zeta omega_n its decay rate and Delta the
drive's detuning. Linearised about the resonance, its phase error e (rad) and its log
amplitude follow their steady values through one first-order lag of time constant
tau = 1 / sigma = 1 / (2 pi zeta f_n):

    tau e' = u - e,   u = (f_n - f) / (zeta f_n)          (the phase loop; e ~ u in steady state)
    tau l' = ln V + const - l,   l = ln |a|               (the amplitude loop)

So both loops see the same plant in normalised units: the phase loop's input is the
detuning in half-bandwidths (zeta f_n Hz), the amplitude loop's the log of the drive.

The loop samples it every ``interval_s`` T: the measurement y_k is the plant's output
averaged over a window of W s ending at the update (the demodulation over whole cycles),
and the command computed from it acts ``delay_s`` d later (the time to send it) and holds
until the next one (zero-order hold). The controller is a PI in velocity form,

    c_k = c_(k-1) + Kp (y_k - y_(k-1)) + Ki y_k,   u_k = u_0 - rho c_k,

with c in the loop's model units (half-bandwidths of the model's damping ratio for the
phase loop; nepers for the amplitude loop) and rho the true plant gain over the model's
(1 when the damping ratio the loop assumes is the ring's; the amplitude loop's is 1).

Everything here is exact for that linear model: the plant is discretised in closed form
(no Euler step), :func:`closed_loop` gives the 4 x 4 update matrix of the state
[x_k, u_(k-1), y_(k-1), y_k], :func:`margins` the gain and phase margins of the open loop
L(z) = rho C(z) P(z) on the unit circle, :func:`step_response` the error after a step of
the natural frequency. ``manuals/theory.md`` derives the defaults from it.
"""

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from labgyro.errors import InputError
from labgyro.validation import require_non_negative, require_positive

#: Points of the unit-circle grid the margins are read on (between 0 and Nyquist).
MARGIN_GRID = 20_001


@dataclass(frozen=True)
class LoopTiming:
    """How the loop samples the plant.

    Attributes:
        interval_s: T, time between two updates, s (> 0).
        window_s: W, the averaging window ending at each update, s (0 < W <= T).
        delay_s: d, from an update to its command acting, s (0 <= d < T).
        time_constant_s: tau, the plant's lag, s (> 0).
    """

    interval_s: float
    window_s: float
    delay_s: float
    time_constant_s: float

    def __post_init__(self) -> None:
        interval = require_positive("update interval", self.interval_s, "s")
        window = require_positive("window", self.window_s, "s")
        delay = require_non_negative("command delay", self.delay_s, "s")
        require_positive("plant time constant", self.time_constant_s, "s")
        if window > interval * (1.0 + 1e-12):
            raise InputError(
                f"window {window:g} s must not be longer than the update interval {interval:g} s"
            )
        if delay >= interval:
            raise InputError(
                f"command delay {delay:g} s must be shorter than the update interval {interval:g} s"
            )


@dataclass(frozen=True)
class PlantSteps:
    """The plant over one interval: x_(k+1) = a x_k + b_old u_(k-1) + b_new u_k and the
    window's mean y_(k+1) = c x_k + d_old u_(k-1) + d_new u_k (the command u_(k-1) acts
    for the first d s of the interval, u_k for the rest)."""

    a: float
    b_old: float
    b_new: float
    c: float
    d_old: float
    d_new: float


@dataclass(frozen=True)
class Margins:
    """Stability margins of the open loop L(z) = rho C(z) P(z).

    Attributes:
        gain_margin: the factor by which the loop gain may grow before instability
            (inf if the phase never reaches -180 deg).
        phase_margin_deg: 180 deg + arg L at the gain crossover |L| = 1, deg (nan if
            |L| never crosses 1).
        crossover_hz: frequency of that crossover, Hz.
        spectral_radius: largest |pole| of the closed loop (< 1: stable).
        decay_updates: updates in which the slowest closed-loop mode falls by a factor e,
            -1 / ln(radius) (inf when not stable).
    """

    gain_margin: float
    phase_margin_deg: float
    crossover_hz: float
    spectral_radius: float
    decay_updates: float


def plant_steps(timing: LoopTiming) -> PlantSteps:
    """The exact one-interval map of the first-order lag under the delayed hold."""
    tau, interval = timing.time_constant_s, timing.interval_s
    window, delay = min(timing.window_s, interval), timing.delay_s

    def response(x0: float, old: float, new: float) -> tuple[float, float]:
        """x(T) and the mean over the window, from x(0) = x0 under (old, new)."""
        x_delay = _lag(x0, old, delay, tau)
        x_end = _lag(x_delay, new, interval - delay, tau)
        start = interval - window
        if start >= delay:  # the window sees the new command only
            x_start = _lag(x_delay, new, start - delay, tau)
            area = _area(x_start, new, window, tau)
        else:
            x_start = _lag(x0, old, start, tau)
            area = _area(x_start, old, delay - start, tau) + _area(
                x_delay, new, interval - delay, tau
            )
        return x_end, area / window

    (a, c), (b_old, d_old), (b_new, d_new) = (
        response(1.0, 0.0, 0.0),
        response(0.0, 1.0, 0.0),
        response(0.0, 0.0, 1.0),
    )
    return PlantSteps(a, b_old, b_new, c, d_old, d_new)


def closed_loop(timing: LoopTiming, kp: float, ki: float, rho: float = 1.0) -> np.ndarray:
    """The closed loop's update matrix M: s_(k+1) = M s_k, s_k = [x_k, u_(k-1), y_(k-1), y_k].

    ``kp``, ``ki``: the PI gains (dimensionless, per update); ``rho``: plant gain over the
    model's (> 0).
    """
    p = plant_steps(timing)
    rho = require_positive("gain ratio rho", rho)
    # u_k = u_(k-1) - rho (kp (y_k - y_(k-1)) + ki y_k), as a row over s_k
    u_row = np.array([0.0, 1.0, rho * kp, -rho * (kp + ki)])
    x_row = np.array([p.a, p.b_old, 0.0, 0.0]) + p.b_new * u_row
    y_row = np.array([p.c, p.d_old, 0.0, 0.0]) + p.d_new * u_row
    return np.vstack([x_row, u_row, [0.0, 0.0, 0.0, 1.0], y_row])


def open_loop(
    timing: LoopTiming, kp: float, ki: float, frequencies_hz: npt.ArrayLike, rho: float = 1.0
) -> np.ndarray:
    """L(z) = rho C(z) P(z) at z = exp(j 2 pi f T) for ``frequencies_hz`` (0 < f <= 1/(2T))."""
    p = plant_steps(timing)
    f = np.asarray(frequencies_hz, dtype=float)
    z = np.exp(2j * math.pi * f * timing.interval_s)
    inverse = 1.0 / z
    plant = (p.c * (p.b_old * inverse + p.b_new) / (z - p.a) + p.d_old * inverse + p.d_new) / z
    controller = (kp * (1.0 - inverse) + ki) / (1.0 - inverse)
    return rho * controller * plant


def margins(timing: LoopTiming, kp: float, ki: float, rho: float = 1.0) -> Margins:
    """Gain and phase margins, crossover, and the closed loop's radius and decay time."""
    nyquist = 0.5 / timing.interval_s
    f = np.linspace(nyquist * 1e-5, nyquist, MARGIN_GRID)
    loop = open_loop(timing, kp, ki, f, rho)
    magnitude = np.abs(loop)
    phase = np.unwrap(np.angle(loop))
    gain_margin = math.inf
    below = np.flatnonzero((phase[:-1] > -math.pi) & (phase[1:] <= -math.pi))
    if below.size:
        k = below[0]
        fraction = (phase[k] + math.pi) / (phase[k] - phase[k + 1])
        gain_margin = 1.0 / float(magnitude[k] + fraction * (magnitude[k + 1] - magnitude[k]))
    phase_margin, crossover = math.nan, math.nan
    crossing = np.flatnonzero((magnitude[:-1] >= 1.0) & (magnitude[1:] < 1.0))
    if crossing.size:
        k = crossing[0]
        fraction = (magnitude[k] - 1.0) / (magnitude[k] - magnitude[k + 1])
        crossover = float(f[k] + fraction * (f[k + 1] - f[k]))
        at = float(phase[k] + fraction * (phase[k + 1] - phase[k]))
        phase_margin = math.degrees(math.pi + at)
    radius = spectral_radius(timing, kp, ki, rho)
    decay = -1.0 / math.log(radius) if 0.0 < radius < 1.0 else math.inf
    return Margins(gain_margin, phase_margin, crossover, radius, decay)


def spectral_radius(timing: LoopTiming, kp: float, ki: float, rho: float = 1.0) -> float:
    """Largest |eigenvalue| of :func:`closed_loop` (< 1: the loop is stable)."""
    return float(np.max(np.abs(np.linalg.eigvals(closed_loop(timing, kp, ki, rho)))))


def step_response(
    timing: LoopTiming, kp: float, ki: float, updates: int, rho: float = 1.0
) -> npt.NDArray[np.float64]:
    """The measured error y_1..y_n after the natural frequency steps by one unit.

    Before the step the loop was at rest on the resonance; just after its update 0 the
    detuning becomes 1 (one half-bandwidth, or one neper): y_k is then the error the loop
    measures at its k-th update.
    """
    if not (isinstance(updates, int) and updates >= 1):
        raise InputError(f"updates {updates!r} must be an integer >= 1")
    matrix = closed_loop(timing, kp, ki, rho)
    state = np.array([0.0, 1.0, 0.0, 0.0])  # x_0 = 0, u = 1 from the step, nothing measured
    errors = []
    for _ in range(updates):
        state = matrix @ state
        errors.append(state[3])
    return np.array(errors)


def settling_updates(response: npt.ArrayLike, band: float) -> int:
    """The first update from which every |y| of ``response`` stays within ``band``
    (the length of the response if the last one is outside)."""
    y = np.abs(np.asarray(response, dtype=float))
    band = require_positive("band", band)
    outside = np.flatnonzero(y > band)
    return 1 if outside.size == 0 else int(outside[-1]) + 2


def _lag(x0: float, u: float, duration: float, tau: float) -> float:
    return u + (x0 - u) * math.exp(-duration / tau)


def _area(x0: float, u: float, duration: float, tau: float) -> float:
    return u * duration + (x0 - u) * tau * -math.expm1(-duration / tau)
