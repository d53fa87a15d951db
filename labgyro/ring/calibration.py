"""Calibration of a ring's support stiffness to a measured stationary natural frequency.

The thin-ring formulas give the macro ring of Table 5.1 about 7.5 Hz, while the rig
measured 10.4 Hz (Table 5.2). The geometry is kept and a radial support stiffness k_r
(eq. A.23) is added. kappa1 is linear in k_r,

    kappa1(k_r) = kappa1(0) + b~ k_r / (rho A (a~ + b~)),

so the stiffness that gives a target frequency is found in closed form.
"""

import dataclasses
import math

from labgyro.errors import InputError
from labgyro.ring.constants import Kappa2Form, ring_constants, stiffness_parameters
from labgyro.ring.geometry import RingGeometry, SupportStiffness


def calibrate_radial_support(geometry: RingGeometry, frequency_hz: float) -> RingGeometry:
    """``geometry`` with the radial support that makes sqrt(kappa1) = 2 pi ``frequency_hz``.

    The circumferential support is kept; any radial support already present is replaced.
    Raises InputError when the target is below the frequency without radial support
    (that would need a negative stiffness).
    """
    if not (math.isfinite(frequency_hz) and frequency_hz > 0.0):
        raise InputError(f"calibration frequency {frequency_hz!r} Hz must be finite and > 0")
    free = dataclasses.replace(
        geometry,
        supports=SupportStiffness(circumferential=geometry.supports.circumferential),
    )
    # kappa1 does not depend on the kappa2 form; the consistent form is defined for every n.
    kappa1_free = ring_constants(free, Kappa2Form.CONSISTENT).kappa1
    kappa1_target = (2.0 * math.pi * frequency_hz) ** 2
    free_hz = math.sqrt(kappa1_free) / (2.0 * math.pi)
    if kappa1_target < kappa1_free:
        raise InputError(
            f"calibration frequency {frequency_hz:g} Hz is below the {free_hz:.4g} Hz of ring "
            f"{geometry.name!r} without radial support; a support can only raise it"
        )
    a, b, _ = stiffness_parameters(free)
    radial = (kappa1_target - kappa1_free) * free.density * free.area * (a + b) / b
    return dataclasses.replace(
        free,
        supports=SupportStiffness(radial=radial, circumferential=free.supports.circumferential),
    )
