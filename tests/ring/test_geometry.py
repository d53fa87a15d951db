"""Validation of ring geometries: every bad value is refused with its name and limit."""

import dataclasses
import math
import warnings

import pytest

from labgyro.errors import InputError
from labgyro.ring import PRESETS, RingGeometry, SupportStiffness, ThinRingWarning, preset

FIELDS = {
    "density": "density",
    "youngs_modulus": "Young's modulus",
    "radius": "radius",
    "thickness": "thickness",
    "width": "width",
}


@pytest.mark.parametrize("field", FIELDS)
@pytest.mark.parametrize("bad", [0.0, -1.0, math.nan, math.inf, "1.0"])
def test_bad_dimension_is_refused_with_its_name(field, bad):
    with pytest.raises(InputError) as raised:
        dataclasses.replace(preset("mems"), **{field: bad})
    message = str(raised.value)
    assert FIELDS[field] in message
    assert repr(bad) in message
    assert "must be finite and > 0" in message


@pytest.mark.parametrize("mode", [0, 1, 2.0, -2])
def test_mode_number_must_be_an_integer_of_at_least_two(mode):
    with pytest.raises(InputError, match=r"n = .* must be an integer >= 2"):
        dataclasses.replace(preset("mems"), mode=mode)


@pytest.mark.parametrize("bad", [-1.0, math.nan, math.inf])
def test_bad_support_stiffness_is_refused(bad):
    with pytest.raises(InputError, match="radial support stiffness"):
        SupportStiffness(radial=bad)
    with pytest.raises(InputError, match="circumferential support stiffness"):
        SupportStiffness(circumferential=bad)


def test_thick_ring_is_warned():
    with pytest.warns(ThinRingWarning, match=r"\(h/r\)\^2 = 0.04"):
        RingGeometry(density=1.0, youngs_modulus=1.0, radius=1.0, thickness=0.2, width=1.0)


@pytest.mark.parametrize("name", sorted(PRESETS))
def test_presets_are_thin_rings(name):
    with warnings.catch_warnings():
        warnings.simplefilter("error", ThinRingWarning)
        dataclasses.replace(preset(name))


def test_presets_hold_the_thesis_tables():
    mems, macro = preset("mems"), preset("macro")
    assert (mems.density, mems.youngs_modulus, mems.radius, mems.thickness, mems.width) == (
        8800.0,
        210e9,
        500e-6,
        12.5e-6,
        30e-6,
    )  # Table 2.1
    assert (macro.density, macro.youngs_modulus, macro.radius, macro.thickness) == (
        7833.41,
        206.84e9,
        92.5e-3,
        0.1016e-3,
    )  # Table 5.1
    assert macro.width == 150e-3  # the cylinder's axial length


def test_unknown_preset_lists_the_known_ones():
    with pytest.raises(InputError, match=r"'nano'.*mems, macro"):
        preset("nano")


def test_modal_mass_is_the_kinetic_energy_of_the_mode_shape():
    """Integrate rho A r (u_r'^2 + u_theta'^2) over the ring for q' = 1 numerically."""
    geometry = preset("macro")
    n, points = geometry.mode, 4096
    theta = [2 * math.pi * k / points for k in range(points)]
    integral = sum(math.cos(n * t) ** 2 + (math.sin(n * t) / n) ** 2 for t in theta)
    integral *= 2 * math.pi / points
    expected = geometry.density * geometry.area * geometry.radius * integral
    assert geometry.modal_mass == pytest.approx(expected, rel=1e-12)
    assert geometry.mass == pytest.approx(
        2 * math.pi * geometry.radius * geometry.width * geometry.thickness * geometry.density
    )
