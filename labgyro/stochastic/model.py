"""The ring SDE of thesis eq. 3.13: dX = A(t) X dt + B(t) X dW, for many parameter sets at once.

With the table rate Omega = Omega0(t) + mu0 xi(t), xi white noise, and
X = [q1, q1', q2, q2'] (m, m/s), the reduced equations of motion
M q'' + (2 Omega gamma J + D) q' + ((kappa1 + kappa2 Omega^2) I + Omega' gamma J) q = 0,
J = [[0, -1], [1, 0]], become, dropping mu0^2 xi^2 as the thesis does,

    A(t) = first-order matrix of M, C = 2 Omega0 gamma J + D,
           K = (kappa1 + kappa2 Omega0^2) I [+ Omega0' gamma J]
    B(t) = first-order matrix of M, C = 2 mu0 gamma J, K = 2 kappa2 mu0 Omega0 I,
           with the noise in the accelerations only.

The rate-derivative term Omega0' gamma J is left out unless asked for (the thesis drops
it); the derivative of the noise itself is always left out. The noise is read in one
of two ways, and the choice is explicit in every call:

- ``ito`` (the thesis): dX = A X dt + B X dW as an Ito equation;
- ``stratonovich`` (the white-noise limit of a physical, band-limited rate noise):
  dX = A X dt + B X o dW, which is the Ito equation with drift A + B^2 / 2.

Every object here carries the Ito drift (:meth:`RingSDE.drift`); schemes that work in
Stratonovich form subtract B^2 / 2 themselves.
"""

from dataclasses import dataclass, field
from enum import StrEnum

import numpy as np

from labgyro.errors import InputError
from labgyro.ring import (
    RingConstants,
    first_order_matrix,
    modal_system,
    natural_frequencies,
    validated_mass_matrix,
)
from labgyro.stochastic.profiles import ConstantRate, RateFunction, RateProfile, ThesisRamp
from labgyro.validation import require_choice

_J = np.array([[0.0, -1.0], [1.0, 0.0]])


class Interpretation(StrEnum):
    """How the white-noise SDE is read."""

    ITO = "ito"
    STRATONOVICH = "stratonovich"


@dataclass(frozen=True)
class RingSDE:
    """The ring SDE for P parameter sets (damping ratio, intensity) sharing one ring and profile.

    Attributes:
        constants: ring constants (gamma, kappa1, kappa2).
        interpretation: ``ito`` or ``stratonovich`` (no default: say which).
        damping_ratio: zeta, >= 0; a scalar or an array, broadcast with ``intensity``.
        intensity: raw noise intensity mu0 of the rate, rad/s per sqrt(Hz) (rad/sqrt(s)), >= 0.
        profile: the nominal rate Omega0(t); the thesis's ramp to 2 pi rad/s by default.
        mass_matrix: 2 x 2 mass matrix (identity: uniform ring).
        rate_derivative_terms: keep the Omega0' gamma J stiffness term.
        damping_frequencies: (w01, w02) in rad/s for D = 2 zeta diag(w01, w02); by default
            the natural frequencies at the profile's reference rate with this mass matrix.
    """

    constants: RingConstants
    interpretation: Interpretation
    damping_ratio: np.ndarray
    intensity: np.ndarray
    profile: RateProfile = field(default_factory=ThesisRamp)
    mass_matrix: np.ndarray = field(default_factory=lambda: np.eye(2))
    rate_derivative_terms: bool = False
    damping_frequencies: tuple[float, float] | None = None

    def __post_init__(self) -> None:
        interpretation = require_choice(Interpretation, self.interpretation, "noise interpretation")
        object.__setattr__(self, "interpretation", interpretation)
        zeta, mu0 = (
            np.atleast_1d(np.asarray(v, dtype=float)) for v in (self.damping_ratio, self.intensity)
        )
        if zeta.ndim != 1 or mu0.ndim != 1:
            raise InputError("damping ratios and intensities must be scalars or 1-D arrays")
        try:
            zeta, mu0 = np.broadcast_arrays(zeta, mu0)
        except ValueError:
            raise InputError(
                f"{zeta.size} damping ratios and {mu0.size} intensities do not pair up"
            ) from None
        for label, values in (("damping ratio", zeta), ("intensity mu0", mu0)):
            bad = values[~np.isfinite(values) | (values < 0.0)]
            if bad.size:
                raise InputError(f"{label} {float(bad[0])!r} must be finite and >= 0")
        object.__setattr__(self, "damping_ratio", zeta.copy())
        object.__setattr__(self, "intensity", mu0.copy())
        if not isinstance(self.profile, ConstantRate | ThesisRamp | RateFunction):
            raise InputError(f"rate profile {self.profile!r} is not a labgyro rate profile")
        object.__setattr__(self, "mass_matrix", validated_mass_matrix(self.mass_matrix))
        if self.damping_frequencies is None:
            reference = modal_system(
                self.constants, rate=self.profile.reference_rate, mass_matrix=self.mass_matrix
            )
            object.__setattr__(self, "damping_frequencies", tuple(natural_frequencies(reference)))

    @property
    def size(self) -> int:
        """The number P of parameter sets."""
        return self.damping_ratio.size

    @property
    def noise_rotation_rate(self) -> np.ndarray:
        """theta = 2 mu0 gamma / sqrt(det M), rad/sqrt(s): B^3 = -theta^2 B (shape (P,))."""
        return (
            2.0 * self.intensity * self.constants.gamma / np.sqrt(np.linalg.det(self.mass_matrix))
        )

    def rates(self, times: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Omega0(t) (rad/s) and Omega0'(t) (rad/s^2) at ``times`` (s)."""
        return self.profile(np.asarray(times, dtype=float))

    def diffusion(self, times: np.ndarray | float) -> np.ndarray:
        """B(t), shape (*times.shape, P, 4, 4), 1/sqrt(s)."""
        rate, _ = self.rates(times)
        mu0 = self.intensity[:, None, None]
        velocity = 2.0 * self.constants.gamma * mu0 * _J
        stiffness = 2.0 * self.constants.kappa2 * mu0 * rate[..., None, None, None] * np.eye(2)
        return first_order_matrix(self.mass_matrix, velocity, stiffness, kinematic=False)

    def drift(self, times: np.ndarray | float) -> np.ndarray:
        """The Ito drift at ``times``: A(t) (ito) or A(t) + B(t)^2 / 2 (stratonovich), 1/s."""
        drift = self._deterministic_drift(times)
        if self.interpretation is Interpretation.STRATONOVICH:
            diffusion = self.diffusion(times)
            drift = drift + 0.5 * diffusion @ diffusion
        return drift

    def _deterministic_drift(self, times: np.ndarray | float) -> np.ndarray:
        rate, derivative = self.rates(times)
        rate = rate[..., None, None, None]
        gamma = self.constants.gamma
        damping = 2.0 * self.damping_ratio[:, None, None] * np.diag(self.damping_frequencies)
        velocity = 2.0 * gamma * rate * _J + damping
        stiffness = (self.constants.kappa1 + self.constants.kappa2 * rate**2) * np.eye(2)
        if self.rate_derivative_terms:
            stiffness = stiffness + derivative[..., None, None, None] * gamma * _J
        return first_order_matrix(self.mass_matrix, velocity, stiffness)
