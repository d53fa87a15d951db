"""Ring constants against the classical thin-ring limits they must approach."""

import dataclasses
import math
from fractions import Fraction

import pytest

from labgyro.errors import InputError
from labgyro.ring import (
    Kappa2Form,
    SupportStiffness,
    preset,
    ring_constants,
    stiffness_determinant,
    stiffness_parameters,
)


def slenderness(geometry):
    return (geometry.thickness / geometry.radius) ** 2


def classical_kappa1(geometry):
    """Inextensional thin ring: w^2 = n^2 (n^2 - 1)^2 / (n^2 + 1) * E I / (rho A r^4)."""
    n = geometry.mode
    return (
        n**2
        * (n**2 - 1) ** 2
        / (n**2 + 1)
        * geometry.youngs_modulus
        * geometry.second_moment
        / (geometry.density * geometry.area * geometry.radius**4)
    )


@pytest.mark.parametrize("name", ["mems", "macro"])
@pytest.mark.parametrize("mode", [2, 3, 4])
def test_gamma_is_bryans_factor_in_the_thin_ring_limit(name, mode):
    geometry = dataclasses.replace(preset(name), mode=mode)
    gamma = ring_constants(geometry, Kappa2Form.CONSISTENT).gamma
    bryan = 2 * mode / (mode**2 + 1)
    assert gamma == pytest.approx(bryan, rel=10 * mode**4 * slenderness(geometry))


def test_gamma_is_0_8_for_the_wine_glass_mode():
    assert ring_constants(preset("mems")).gamma == pytest.approx(0.8, abs=1e-4)


@pytest.mark.parametrize("name", ["mems", "macro"])
@pytest.mark.parametrize("mode", [2, 3])
def test_kappa1_is_the_classical_inextensional_frequency(name, mode):
    geometry = dataclasses.replace(preset(name), mode=mode)
    kappa1 = ring_constants(geometry, Kappa2Form.CONSISTENT).kappa1
    assert kappa1 == pytest.approx(
        classical_kappa1(geometry), rel=10 * mode**4 * slenderness(geometry)
    )


def test_mems_frequency_differs_from_the_thesis_tables_by_about_five_percent():
    computed = ring_constants(preset("mems")).stationary_frequency
    assert computed == pytest.approx(math.sqrt(classical_kappa1(preset("mems"))), rel=1e-3)
    assert computed == pytest.approx(1.892e5, rel=5e-4)
    thesis = 1.9864e5  # Tables 4.2 and 4.3
    assert 1.04 < thesis / computed < 1.06


def test_macro_ring_by_the_thin_ring_formulas_is_near_7_5_hz():
    frequency_hz = ring_constants(preset("macro")).stationary_frequency / (2 * math.pi)
    assert frequency_hz == pytest.approx(
        math.sqrt(classical_kappa1(preset("macro"))) / (2 * math.pi), rel=1e-5
    )
    assert 7.4 < frequency_hz < 7.6


@pytest.mark.parametrize("name", ["mems", "macro"])
def test_kappa2_forms_approach_their_thin_ring_limits(name):
    """Thin ring: b~c~/(a~+b~)^2 -> n^2/(n^2+1)^2, n^2(b~+c~-4a~)/(a~+b~) -> n^2(n^2-3)/(n^2+1)."""
    n = 2
    leading = n**2 * (n**2 - 3) / (n**2 + 1)
    code = ring_constants(preset(name), Kappa2Form.THESIS_CODE).kappa2
    consistent = ring_constants(preset(name), Kappa2Form.CONSISTENT).kappa2
    assert code == pytest.approx(leading - 6 * n**2 / (n**2 + 1) ** 2, abs=2e-3)
    assert code < 0  # the thesis: "kappa2 takes a negative value for the present system"
    assert consistent == pytest.approx(leading, abs=2e-3)


def test_thesis_code_kappa2_is_only_defined_for_the_wine_glass_mode():
    with pytest.raises(InputError, match="n = 3"):
        ring_constants(dataclasses.replace(preset("mems"), mode=3))


def test_unknown_kappa2_form_is_named():
    with pytest.raises(InputError, match=r"'textbook'.*thesis-code, consistent"):
        ring_constants(preset("mems"), "textbook")


@pytest.mark.parametrize("name", ["mems", "macro"])
@pytest.mark.parametrize("supports", [SupportStiffness(), SupportStiffness(300.0, 20.0)])
def test_stiffness_determinant_equals_the_exact_rational_difference(name, supports):
    """b~ c~ - n^2 a~^2 in exact rational arithmetic from the geometry's own numbers."""
    geometry = dataclasses.replace(preset(name), supports=supports)
    modulus, radius = Fraction(geometry.youngs_modulus), Fraction(geometry.radius)
    width, thickness = Fraction(geometry.width), Fraction(geometry.thickness)
    bending = modulus * width * thickness**3 / 12 / radius**4
    stretching = modulus * width * thickness / radius**2
    k_r, k_theta = Fraction(supports.radial), Fraction(supports.circumferential)
    a = 4 * bending + stretching
    b = 4 * (bending + stretching) + k_theta
    c = 16 * bending + stretching + k_r
    assert stiffness_determinant(geometry) == pytest.approx(float(b * c - 4 * a * a), rel=1e-13)
    # The direct difference of the rounded parameters is what loses digits:
    a_, b_, c_ = stiffness_parameters(geometry)
    assert (b_ * c_ - 4 * a_ * a_) == pytest.approx(float(b * c - 4 * a * a), rel=1e-6)
