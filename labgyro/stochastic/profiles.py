"""Nominal table-rate profiles Omega0(t), rad/s, and their derivatives, rad/s^2.

A profile is called with an array of times (s) and returns (rate, rate_derivative),
both arrays of the same shape. ``reference_rate`` is the rate at which the damping
frequencies w01, w02 are taken (the thesis takes them at its final 2 pi rad/s) and
``settled_after`` the time from which the rate no longer changes (``math.inf`` if it
always may), which lets integrators reuse one step matrix after it.
"""

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from labgyro.errors import InputError
from labgyro.validation import require_finite


@dataclass(frozen=True)
class ConstantRate:
    """Omega0(t) = ``rate`` (rad/s)."""

    rate: float

    def __post_init__(self) -> None:
        require_finite("constant rate", self.rate, "rad/s")

    @property
    def reference_rate(self) -> float:
        return self.rate

    @property
    def settled_after(self) -> float:
        return 0.0

    def __call__(self, times: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        times = np.asarray(times, dtype=float)
        return np.full_like(times, self.rate), np.zeros_like(times)


@dataclass(frozen=True)
class ThesisRamp:
    """The smooth cubic ramp of Appendix B.2 from 0 to ``final_rate`` over ``ramp_time``.

    Omega0(t) = final_rate (3 (t/tf)^2 - 2 (t/tf)^3) for t <= tf, then final_rate.
    Defaults: 2 pi rad/s over 5 ms.
    """

    final_rate: float = 2.0 * math.pi
    ramp_time: float = 5e-3

    def __post_init__(self) -> None:
        require_finite("ramp final rate", self.final_rate, "rad/s")
        require_finite("ramp time", self.ramp_time, "s")
        if self.ramp_time <= 0.0:
            raise InputError(f"ramp time {self.ramp_time!r} s must be > 0")

    @property
    def reference_rate(self) -> float:
        return self.final_rate

    @property
    def settled_after(self) -> float:
        return self.ramp_time

    def __call__(self, times: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        fraction = np.clip(np.asarray(times, dtype=float) / self.ramp_time, 0.0, 1.0)
        rate = self.final_rate * fraction**2 * (3.0 - 2.0 * fraction)
        derivative = 6.0 * self.final_rate / self.ramp_time * fraction * (1.0 - fraction)
        return rate, derivative


@dataclass(frozen=True)
class RateFunction:
    """A user profile: ``rate(t)`` (rad/s, vectorised over t in s) and optionally its derivative.

    Without ``derivative`` it is taken by central differences with step ``step`` (s).
    ``reference_rate`` must be given: it sets the damping frequencies.
    """

    rate: Callable[[np.ndarray], np.ndarray]
    reference_rate: float
    derivative: Callable[[np.ndarray], np.ndarray] | None = None
    step: float = 1e-7
    settled_after: float = field(default=math.inf)

    def __post_init__(self) -> None:
        require_finite("reference rate", self.reference_rate, "rad/s")
        if not callable(self.rate):
            raise InputError(f"rate profile {self.rate!r} must be a function of time")

    def __call__(self, times: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        times = np.asarray(times, dtype=float)
        rate = np.broadcast_to(np.asarray(self.rate(times), dtype=float), times.shape)
        if self.derivative is not None:
            derivative = np.asarray(self.derivative(times), dtype=float)
        else:
            ahead = np.asarray(self.rate(times + self.step), dtype=float)
            behind = np.asarray(self.rate(times - self.step), dtype=float)
            derivative = (ahead - behind) / (2.0 * self.step)
        derivative = np.broadcast_to(derivative, times.shape)
        if not (np.all(np.isfinite(rate)) and np.all(np.isfinite(derivative))):
            raise InputError("the rate profile returned a non-finite rate or derivative")
        return rate.copy(), derivative.copy()


RateProfile = ConstantRate | ThesisRamp | RateFunction
