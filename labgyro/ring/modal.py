"""The reduced equations of motion M q'' + (G + D) q' + K q = F and what follows from them.

q = [q1, q2] are the flexural amplitudes (m) of the drive and sense configurations of
the n-th mode (thesis eq. 2.2). All matrices are per unit modal mass:

    G = [[0, -2 Omega gamma], [2 Omega gamma, 0]]              1/s
    D = diag(2 zeta w01, 2 zeta w02)                            1/s
    K = [[kappa1 + kappa2 Omega^2, -Omega' gamma],
         [Omega' gamma, kappa1 + kappa2 Omega^2]]               1/s^2

with Omega the table rate (rad/s) and Omega' its derivative (rad/s^2). The first-order
form uses the thesis's state order X = [q1, q1', q2, q2'] (Section 3.3).
"""

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from scipy import optimize

from labgyro.errors import InputError, NumericalError
from labgyro.ring.constants import RingConstants
from labgyro.ring.geometry import RingGeometry
from labgyro.ring.mass import validated_mass_matrix
from labgyro.validation import require_finite, require_non_negative

#: Largest relative disagreement allowed between the polynomial's and the eigenvalues' frequencies.
CROSS_CHECK_TOLERANCE = 1e-7


class NaturalFrequencies(NamedTuple):
    """The two natural frequencies of the flexural mode pair, rad/s, omega1 <= omega2."""

    omega1: float
    omega2: float


@dataclass(frozen=True)
class ModalSystem:
    """M q'' + (G + D) q' + K q = F, every matrix 2 x 2 and per unit modal mass."""

    mass: np.ndarray
    gyroscopic: np.ndarray
    damping: np.ndarray
    stiffness: np.ndarray

    @property
    def velocity_matrix(self) -> np.ndarray:
        """G + D, 1/s."""
        return self.gyroscopic + self.damping

    def conservative(self) -> "ModalSystem":
        """The same system without viscous damping D."""
        return ModalSystem(self.mass, self.gyroscopic, np.zeros((2, 2)), self.stiffness)

    def first_order_matrix(self) -> np.ndarray:
        """A of X' = A X for X = [q1, q1', q2, q2'] (m, m/s)."""
        return first_order_matrix(self.mass, self.velocity_matrix, self.stiffness)

    def characteristic_polynomial(self) -> np.ndarray:
        """Coefficients (highest power first) of det(M L^2 + (G + D) L + K) in L, 1/s."""
        entries = [
            [
                np.array([self.mass[i, j], self.velocity_matrix[i, j], self.stiffness[i, j]], float)
                for j in range(2)
            ]
            for i in range(2)
        ]
        return np.polysub(
            np.polymul(entries[0][0], entries[1][1]), np.polymul(entries[0][1], entries[1][0])
        )

    def eigenvalues(self) -> np.ndarray:
        """Eigenvalues of the first-order system, 1/s, sorted by imaginary part."""
        values = np.linalg.eigvals(self.first_order_matrix())
        return values[np.argsort(values.imag)]

    def receptance(self, frequency: np.ndarray | float) -> np.ndarray:
        """H(w) = (K - w^2 M + j w (G + D))^-1, shape (..., 2, 2), m per (m/s^2) of modal force.

        ``frequency`` is the angular excitation frequency w in rad/s; element [i, j] is the
        complex amplitude of q_i per unit modal force on coordinate j.
        """
        w = np.asarray(frequency, dtype=float)[..., None, None]
        dynamic = self.stiffness - w**2 * self.mass + 1j * w * self.velocity_matrix
        return np.linalg.inv(dynamic)


def first_order_matrix(
    mass: np.ndarray, velocity: np.ndarray, stiffness: np.ndarray, *, kinematic: bool = True
) -> np.ndarray:
    """The 4 x 4 matrix of X' = A X for M q'' + C q' + K q = 0, X = [q1, q1', q2, q2'].

    Rows 1 and 3 (q'') hold -M^-1 K and -M^-1 C; rows 0 and 2 hold the kinematic
    identity q' = q' unless ``kinematic`` is False (as for a diffusion matrix, whose
    noise enters the accelerations only). The arrays may carry leading batch axes.
    """
    mass_inverse = np.linalg.inv(mass)
    stiffness, velocity = np.broadcast_arrays(stiffness, velocity)
    batch = np.broadcast_shapes(mass_inverse.shape[:-2], stiffness.shape[:-2])
    matrix = np.zeros((*batch, 4, 4))
    if kinematic:
        matrix[..., 0, 1] = matrix[..., 2, 3] = 1.0
    matrix[..., 1::2, 0::2] = -mass_inverse @ stiffness
    matrix[..., 1::2, 1::2] = -mass_inverse @ velocity
    return matrix


def modal_system(
    constants: RingConstants,
    *,
    rate: float = 0.0,
    rate_derivative: float = 0.0,
    damping_ratio: float = 0.0,
    mass_matrix: np.ndarray | None = None,
    damping_frequencies: tuple[float, float] | None = None,
) -> ModalSystem:
    """The modal matrices at table rate ``rate`` (rad/s) and ``rate_derivative`` (rad/s^2).

    ``mass_matrix`` defaults to the uniform ring's identity (see :mod:`labgyro.ring.mass`).
    The damping is D = 2 zeta diag(w01, w02) as in the thesis, with (w01, w02) the natural
    frequencies of the undamped system at the same rate and mass unless
    ``damping_frequencies`` (rad/s) are given.
    """
    require_finite("table rate", rate, "rad/s")
    require_finite("rate derivative", rate_derivative, "rad/s^2")
    require_non_negative("damping ratio", damping_ratio)
    mass = np.eye(2) if mass_matrix is None else validated_mass_matrix(mass_matrix)
    coupling = 2.0 * rate * constants.gamma
    gyroscopic = np.array([[0.0, -coupling], [coupling, 0.0]])
    diagonal = constants.stiffness(rate)
    skew = rate_derivative * constants.gamma
    stiffness = np.array([[diagonal, -skew], [skew, diagonal]])
    undamped = ModalSystem(mass, gyroscopic, np.zeros((2, 2)), stiffness)
    if damping_frequencies is None:
        damping_frequencies = natural_frequencies(undamped) if damping_ratio else (0.0, 0.0)
    damping = 2.0 * damping_ratio * np.diag(np.asarray(damping_frequencies, dtype=float))
    return ModalSystem(mass, gyroscopic, damping, stiffness)


def natural_frequencies(system: ModalSystem) -> NaturalFrequencies:
    """Natural frequencies of the undamped system, rad/s, from its characteristic polynomial.

    They are cross-checked against the eigenvalues of the first-order system; a
    disagreement beyond :data:`CROSS_CHECK_TOLERANCE` raises NumericalError.
    """
    undamped = system.conservative()
    from_polynomial = _frequencies_from_polynomial(undamped)
    from_eigenvalues = np.sort(np.abs(undamped.eigenvalues().imag))[::2]
    scale = max(from_polynomial[1], np.finfo(float).tiny)
    disagreement = float(np.max(np.abs(np.asarray(from_polynomial) - from_eigenvalues))) / scale
    if disagreement > CROSS_CHECK_TOLERANCE:
        raise NumericalError(
            f"natural frequencies from the characteristic polynomial {from_polynomial} and from "
            f"the first-order eigenvalues {tuple(from_eigenvalues)} differ by {disagreement:.2e} "
            f"(tolerance {CROSS_CHECK_TOLERANCE:g})"
        )
    return from_polynomial


def drive_resonance(system: ModalSystem, *, drive: int = 0, response: int = 0) -> float:
    """Frequency of the largest |H[response, drive]|, rad/s: the resonance a sweep would find.

    The thesis finds the ring's resonance as the peak of response amplitude against
    excitation frequency (Table 5.2). With a point mass the two modes split and the drive
    sees a mixture of them, weighted by where the mass sits. Needs damping (a finite peak).
    """
    if not np.any(system.damping):
        raise InputError("drive resonance needs a damping ratio > 0 (an undamped peak is infinite)")
    low, high = natural_frequencies(system)
    widest = 2.0 * float(np.max(np.abs(np.diag(system.damping))))
    grid = np.linspace(max(low - 4.0 * widest, 0.5 * low), high + 4.0 * widest, 4001)
    magnitude = np.abs(system.receptance(grid)[:, response, drive])
    best = int(np.argmax(magnitude))
    step = grid[1] - grid[0]
    refined = optimize.minimize_scalar(
        lambda w: -abs(system.receptance(w)[response, drive]),
        bounds=(grid[best] - step, grid[best] + step),
        method="bounded",
        options={"xatol": 1e-12 * grid[best]},
    )
    return float(refined.x)


def modal_force(geometry: RingGeometry, force: float, angle: float) -> np.ndarray:
    """Modal force [F1, F2] (m/s^2) of a radial point force ``force`` (N) at ``angle`` (rad).

    F = force [cos(n angle), sin(n angle)] / m_q: the force's virtual work on each
    coordinate per unit modal mass.
    """
    require_finite("force", force, "N")
    require_finite("force angle", angle, "rad")
    n = geometry.mode
    return force * np.array([math.cos(n * angle), math.sin(n * angle)]) / geometry.modal_mass


def _frequencies_from_polynomial(undamped: ModalSystem) -> NaturalFrequencies:
    coefficients = undamped.characteristic_polynomial()
    mass, stiffness = undamped.mass, undamped.stiffness
    biquadratic = coefficients[1] == 0.0 and coefficients[3] == 0.0
    if biquadratic and stiffness[0, 1] == 0.0 and stiffness[0, 0] == stiffness[1, 1] > 0.0:
        return _biquadratic_frequencies(mass, stiffness[0, 0], undamped.gyroscopic[1, 0])
    roots = np.roots(coefficients)
    frequencies = np.sort(np.abs(roots.imag))[::2]
    return NaturalFrequencies(float(frequencies[0]), float(frequencies[1]))


def _biquadratic_frequencies(mass: np.ndarray, s: float, g: float) -> NaturalFrequencies:
    """Roots w^2 of det(M) w^4 - (tr(M) s + g^2) w^2 + s^2 = 0 without cancellation.

    The discriminant is written as a sum of non-negative terms, and the smaller root is
    taken from the product of the roots, so equal frequencies come out equal.
    """
    trace = mass[0, 0] + mass[1, 1]
    determinant = mass[0, 0] * mass[1, 1] - mass[0, 1] * mass[1, 0]
    middle = trace * s + g * g
    discriminant = (
        s * s * ((mass[0, 0] - mass[1, 1]) ** 2 + 4.0 * mass[0, 1] * mass[1, 0])
        + 2.0 * trace * s * g * g
        + g**4
    )
    upper = middle + math.sqrt(max(discriminant, 0.0))
    lower_squared, upper_squared = sorted((2.0 * s * s / upper, upper / (2.0 * determinant)))
    return NaturalFrequencies(math.sqrt(lower_squared), math.sqrt(upper_squared))
