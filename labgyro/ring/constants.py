"""Ring constants gamma, kappa1, kappa2 of the reduced two-coordinate model (thesis 2.3, B.2).

With A = b h, I = b h^3 / 12 and the stiffness parameters of eq. A.23 at zero rate,

    a~ = n^2 E I / r^4 + E A / r^2
    b~ = n^2 (E I / r^4 + E A / r^2) + k_theta
    c~ = n^4 E I / r^4 + E A / r^2 + k_r

(N/m^2), the constants are

    gamma  = (b~ + n^2 a~) / (n (a~ + b~))                   Coriolis coupling, dimensionless
    kappa1 = (b~ c~ - n^2 a~^2) / (rho A (a~ + b~))           1/s^2
    kappa2 = n^2 (b~ + c~ - 4 a~) / (a~ + b~) - 6 (b~ c~ - 4 a~) / (a~ + b~)^2   (thesis code)

The thesis-code kappa2 subtracts a~ from b~ c~, which have different units; the
``consistent`` form subtracts n^2 a~^2 instead (see manuals/theory.md for the
difference and why the code form is the default).
"""

import math
from dataclasses import dataclass
from enum import StrEnum

from labgyro.errors import InputError
from labgyro.ring.geometry import RingGeometry


class Kappa2Form(StrEnum):
    """Which expression for the centrifugal constant kappa2 to use."""

    THESIS_CODE = "thesis-code"
    CONSISTENT = "consistent"


@dataclass(frozen=True)
class RingConstants:
    """Constants of the reduced equations of motion of one ring.

    Attributes:
        gamma: Coriolis coupling factor, dimensionless (2n/(n^2+1) for a thin free ring).
        kappa1: stationary stiffness per unit modal mass, 1/s^2.
        kappa2: centrifugal stiffness factor, dimensionless (stiffness kappa1 + kappa2 Omega^2).
        mode: circumferential wave number n.
        kappa2_form: the expression kappa2 came from.
    """

    gamma: float
    kappa1: float
    kappa2: float
    mode: int = 2
    kappa2_form: Kappa2Form = Kappa2Form.THESIS_CODE

    @property
    def stationary_frequency(self) -> float:
        """Natural frequency of the stationary, uniform ring, sqrt(kappa1), rad/s."""
        return math.sqrt(self.kappa1)

    def stiffness(self, rate: float) -> float:
        """Diagonal stiffness kappa1 + kappa2 Omega^2 at table rate ``rate`` (rad/s), 1/s^2."""
        return self.kappa1 + self.kappa2 * rate**2


def stiffness_parameters(geometry: RingGeometry) -> tuple[float, float, float]:
    """The stiffness parameters (a~, b~, c~) of eq. A.23 at zero rate, N/m^2, supports included."""
    n = geometry.mode
    bending, stretching = _bending_and_stretching(geometry)
    a = n**2 * bending + stretching
    b = n**2 * (bending + stretching) + geometry.supports.circumferential
    c = n**4 * bending + stretching + geometry.supports.radial
    return a, b, c


def stiffness_determinant(geometry: RingGeometry) -> float:
    """b~ c~ - n^2 a~^2, (N/m^2)^2, without the cancellation of the two large products.

    With e = E I / r^4 and f = E A / r^2 (e/f = (h/r)^2 / 12, about 1e-7 for the macro
    ring) the direct difference loses about seven digits; expanded, it is

        n^2 (n^2 - 1)^2 e f + n^2 (e + f) k_r + k_theta (n^4 e + f + k_r).
    """
    n = geometry.mode
    bending, stretching = _bending_and_stretching(geometry)
    radial, circumferential = geometry.supports.radial, geometry.supports.circumferential
    return (
        n**2 * (n**2 - 1) ** 2 * bending * stretching
        + n**2 * (bending + stretching) * radial
        + circumferential * (n**4 * bending + stretching + radial)
    )


def ring_constants(
    geometry: RingGeometry, kappa2_form: Kappa2Form | str = Kappa2Form.THESIS_CODE
) -> RingConstants:
    """gamma, kappa1 and kappa2 of ``geometry``."""
    form = _kappa2_form(kappa2_form)
    n = geometry.mode
    a, b, c = stiffness_parameters(geometry)
    gamma = (b + n**2 * a) / (n * (a + b))
    determinant = stiffness_determinant(geometry)
    kappa1 = determinant / (geometry.density * geometry.area * (a + b))
    if form is Kappa2Form.THESIS_CODE:
        if n != 2:
            raise InputError(
                f"the thesis-code kappa2 is written for mode n = 2 only, not n = {n}; "
                f"use kappa2 form {Kappa2Form.CONSISTENT.value!r}"
            )
        kappa2 = 4 * (b + c - 4 * a) / (a + b) - 6 * (b * c - 4 * a) / (a + b) ** 2
    else:
        kappa2 = (
            n**2 * (b + c - 4 * a) / (a + b) - (2 + n**2) * (b * c - n**2 * a**2) / (a + b) ** 2
        )
    return RingConstants(gamma=gamma, kappa1=kappa1, kappa2=kappa2, mode=n, kappa2_form=form)


def _bending_and_stretching(geometry: RingGeometry) -> tuple[float, float]:
    """E I / r^4 and E A / r^2, N/m^2."""
    modulus, radius = geometry.youngs_modulus, geometry.radius
    return modulus * geometry.second_moment / radius**4, modulus * geometry.area / radius**2


def _kappa2_form(value: Kappa2Form | str) -> Kappa2Form:
    try:
        return Kappa2Form(value)
    except ValueError:
        known = ", ".join(form.value for form in Kappa2Form)
        raise InputError(f"unknown kappa2 form {value!r}; known forms: {known}") from None
