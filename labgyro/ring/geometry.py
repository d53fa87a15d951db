"""Ring geometry and material, the thesis's two presets, and the support stiffness.

The ring is thin, of uniform rectangular cross-section b x h (axial width b, radial
thickness h) about a mean radius r (thesis Section 2.2). All values are SI.
"""

import math
import numbers
import warnings
from dataclasses import dataclass, field

from labgyro.errors import InputError

#: Above this value of (h/r)^2 the thin-ring theory is warned to be doubtful.
THIN_RING_LIMIT = 1e-2


class ThinRingWarning(UserWarning):
    """The ring is too thick for the thin-ring assumption (h/r)^2 << 1."""


@dataclass(frozen=True)
class SupportStiffness:
    """Elastic foundation of the ring (thesis Appendix A, eqs. A.4 and A.23).

    ``radial`` (k_r) and ``circumferential`` (k_theta) are stiffnesses per unit length of
    the ring's circumference, in N/m per m (N/m^2); they add to c~ and b~ of eq. A.23.
    """

    radial: float = 0.0
    circumferential: float = 0.0

    def __post_init__(self) -> None:
        for label, value in (("radial", self.radial), ("circumferential", self.circumferential)):
            if not (isinstance(value, numbers.Real) and math.isfinite(value) and value >= 0.0):
                raise InputError(
                    f"{label} support stiffness {value!r} N/m^2 must be finite and >= 0"
                )


@dataclass(frozen=True)
class RingGeometry:
    """A thin ring and its material, in SI units.

    Attributes:
        density: rho, kg/m^3.
        youngs_modulus: E, Pa.
        radius: mean radius r, m.
        thickness: radial thickness h, m.
        width: axial width b, m (for the macro cylinder, its axial length).
        mode: circumferential wave number n of the flexural mode (2: wine-glass).
        supports: support stiffness, zero for a free ring.
        name: label for output.
    """

    density: float
    youngs_modulus: float
    radius: float
    thickness: float
    width: float
    mode: int = 2
    supports: SupportStiffness = field(default_factory=SupportStiffness)
    name: str = "custom"

    def __post_init__(self) -> None:
        for label, value, unit in (
            ("density", self.density, "kg/m^3"),
            ("Young's modulus", self.youngs_modulus, "Pa"),
            ("radius", self.radius, "m"),
            ("thickness", self.thickness, "m"),
            ("width", self.width, "m"),
        ):
            if not (isinstance(value, numbers.Real) and math.isfinite(value) and value > 0.0):
                raise InputError(f"ring {label} {value!r} {unit} must be finite and > 0")
        if not (isinstance(self.mode, int) and self.mode >= 2):
            raise InputError(f"ring mode number n = {self.mode!r} must be an integer >= 2")
        if not isinstance(self.supports, SupportStiffness):
            raise InputError(f"supports {self.supports!r} must be a SupportStiffness")
        slenderness = (self.thickness / self.radius) ** 2
        if slenderness > THIN_RING_LIMIT:
            warnings.warn(
                f"ring {self.name!r}: (h/r)^2 = {slenderness:.3g} is not << 1 "
                f"(limit {THIN_RING_LIMIT:g}); thin-ring results are doubtful",
                ThinRingWarning,
                stacklevel=3,
            )

    @property
    def area(self) -> float:
        """Cross-section A = b h, m^2."""
        return self.width * self.thickness

    @property
    def second_moment(self) -> float:
        """Second moment of area I = b h^3 / 12, m^4."""
        return self.width * self.thickness**3 / 12.0

    @property
    def mass(self) -> float:
        """Mass of the whole ring, 2 pi r rho A, kg."""
        return 2.0 * math.pi * self.radius * self.density * self.area

    @property
    def modal_mass(self) -> float:
        """Mass m_q of one flexural coordinate, kg: pi r rho A (1 + 1/n^2).

        The kinetic energy of the mode u_r = q cos(n theta), u_theta = -(q/n) sin(n theta)
        is m_q q'^2 / 2; the modal equations of motion are normalised by m_q.
        """
        return math.pi * self.radius * self.density * self.area * (1.0 + 1.0 / self.mode**2)


#: Measured stationary natural frequency of the macro ring, Hz (thesis Table 5.2, anti-nodal probe).
MACRO_MEASURED_FREQUENCY_HZ = 10.4

PRESETS: dict[str, RingGeometry] = {
    # Thesis Table 2.1.
    "mems": RingGeometry(
        density=8800.0,
        youngs_modulus=210e9,
        radius=500e-6,
        thickness=12.5e-6,
        width=30e-6,
        name="mems",
    ),
    # Thesis Table 5.1; the axial length of the cylinder is the ring's width.
    "macro": RingGeometry(
        density=7833.41,
        youngs_modulus=206.84e9,
        radius=92.5e-3,
        thickness=0.1016e-3,
        width=150e-3,
        name="macro",
    ),
}


def preset(name: str) -> RingGeometry:
    """The geometry preset called ``name`` (``mems`` or ``macro``)."""
    try:
        return PRESETS[name]
    except KeyError:
        raise InputError(
            f"unknown ring preset {name!r}; known presets: {', '.join(PRESETS)}"
        ) from None
