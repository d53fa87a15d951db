"""The ring model: presets, ring constants, modal matrices, natural frequencies, mass mismatch.

Pure numerics, SI units (see manuals/theory.md for the equations and the thesis's typos).

>>> from labgyro.ring import preset, ring_constants, modal_system, natural_frequencies
>>> constants = ring_constants(preset("mems"))
>>> round(constants.gamma, 4)
0.8
>>> w1, w2 = natural_frequencies(modal_system(constants, rate=6.283185307179586))
>>> round(w2 - w1, 2)  # the gyroscopic split, about 2 gamma Omega
10.05
"""

from labgyro.ring.calibration import calibrate_radial_support
from labgyro.ring.constants import (
    Kappa2Form,
    RingConstants,
    ring_constants,
    stiffness_determinant,
    stiffness_parameters,
)
from labgyro.ring.geometry import (
    MACRO_MEASURED_FREQUENCY_HZ,
    PRESETS,
    RingGeometry,
    SupportStiffness,
    ThinRingWarning,
    preset,
)
from labgyro.ring.mass import (
    mismatch_mass_matrix,
    point_mass_matrix,
    point_mass_ratio,
    validated_mass_matrix,
)
from labgyro.ring.modal import (
    ModalSystem,
    NaturalFrequencies,
    drive_resonance,
    first_order_matrix,
    modal_force,
    modal_system,
    natural_frequencies,
)

__all__ = [
    "MACRO_MEASURED_FREQUENCY_HZ",
    "PRESETS",
    "Kappa2Form",
    "ModalSystem",
    "NaturalFrequencies",
    "RingConstants",
    "RingGeometry",
    "SupportStiffness",
    "ThinRingWarning",
    "calibrate_radial_support",
    "drive_resonance",
    "first_order_matrix",
    "mismatch_mass_matrix",
    "modal_force",
    "modal_system",
    "natural_frequencies",
    "point_mass_matrix",
    "point_mass_ratio",
    "preset",
    "ring_constants",
    "stiffness_determinant",
    "stiffness_parameters",
    "validated_mass_matrix",
]
