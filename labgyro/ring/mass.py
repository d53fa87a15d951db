"""Mass matrices of the two flexural coordinates: the thesis's mismatch dm and a point mass.

Both are normalised by the modal mass m_q of one coordinate (see
:attr:`~labgyro.ring.geometry.RingGeometry.modal_mass`), so the uniform ring has M = I.

A point mass m_p at angle phi moves with the ring's surface there. With the n-th mode
shapes (thesis eqs. 2.1, A.18)

    u_r     = q1 cos(n phi) + q2 sin(n phi)
    u_theta = (-q1 sin(n phi) + q2 cos(n phi)) / n

its kinetic energy m_p (u_r'^2 + u_theta'^2) / 2 is the quadratic form q'^T dM q' / 2 with

    dM = mu [[c^2 + s^2/n^2,      c s (1 - 1/n^2)],
             [c s (1 - 1/n^2),    s^2 + c^2/n^2  ]],   c = cos(n phi), s = sin(n phi),

and mu = m_p / m_q = 2 f / (1 + 1/n^2) for a mass fraction f = m_p / m_ring.
"""

import math
import numbers

import numpy as np

from labgyro.errors import InputError


def mismatch_mass_matrix(mismatch: float) -> np.ndarray:
    """The thesis's mass matrix diag(1, 1 + dm): extra mass dm on the sensing coordinate."""
    if not (isinstance(mismatch, numbers.Real) and math.isfinite(mismatch) and mismatch > -1.0):
        raise InputError(f"mass mismatch dm = {mismatch!r} must be finite and > -1")
    return np.diag([1.0, 1.0 + float(mismatch)])


def point_mass_ratio(mass_fraction: float, mode: int = 2) -> float:
    """mu = m_p / m_q of a point mass that is ``mass_fraction`` of the ring's mass."""
    return 2.0 * mass_fraction / (1.0 + 1.0 / mode**2)


def point_mass_matrix(
    mass_fraction: float, angle: float, *, mode: int = 2, tangential: bool = True
) -> np.ndarray:
    """Mass matrix I + dM of the ring with a point mass.

    Args:
        mass_fraction: point mass over the ring's mass, >= 0 (0.025 for 2.5 %).
        angle: its position on the ring, rad, from the drive anti-node (q1) at 0.
        mode: circumferential wave number n.
        tangential: include the point mass's circumferential motion; without it the mass
            moves radially only, and at angle pi/(2n) the matrix is the thesis's
            diag(1, 1 + dm) with dm = mu.
    """
    if not (isinstance(mass_fraction, numbers.Real) and math.isfinite(mass_fraction)):
        raise InputError(f"point-mass fraction {mass_fraction!r} must be a finite number")
    if mass_fraction < 0.0:
        raise InputError(f"point-mass fraction {mass_fraction!r} must be >= 0")
    if not (isinstance(angle, numbers.Real) and math.isfinite(angle)):
        raise InputError(f"point-mass angle {angle!r} rad must be finite")
    mu = point_mass_ratio(mass_fraction, mode)
    c, s = math.cos(mode * angle), math.sin(mode * angle)
    radial = np.array([[c * c, c * s], [c * s, s * s]])
    added = radial
    if tangential:
        added = radial + np.array([[s * s, -c * s], [-c * s, c * c]]) / mode**2
    return np.eye(2) + mu * added


def validated_mass_matrix(mass_matrix: np.ndarray) -> np.ndarray:
    """``mass_matrix`` as a float array, if it is a finite, symmetric, positive definite 2 x 2."""
    mass = np.asarray(mass_matrix, dtype=float)
    if mass.shape != (2, 2) or not np.all(np.isfinite(mass)):
        raise InputError(f"mass matrix {mass_matrix!r} must be a finite 2 x 2 array")
    if not np.allclose(mass, mass.T, rtol=1e-12, atol=0.0):
        raise InputError(f"mass matrix {mass.tolist()} must be symmetric")
    if np.min(np.linalg.eigvalsh(mass)) <= 0.0:
        raise InputError(f"mass matrix {mass.tolist()} must be positive definite")
    return mass
