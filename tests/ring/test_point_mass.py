"""The point-mass mass matrix against the kinetic energy of the mode shapes, and what follows."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from labgyro.errors import InputError
from labgyro.ring import (
    calibrate_radial_support,
    drive_resonance,
    mismatch_mass_matrix,
    modal_system,
    natural_frequencies,
    point_mass_matrix,
    point_mass_ratio,
    preset,
    ring_constants,
)

MACRO = calibrate_radial_support(preset("macro"), 10.4)
CONSTANTS = ring_constants(MACRO)


def kinetic_energy_by_quadrature(geometry, velocities, mass_fraction, angle, points=2048):
    """Ring (numerical integral over theta) plus point mass, from u_r, u_theta of the n-th mode."""
    n = geometry.mode
    q1, q2 = velocities

    def surface_velocity(theta):
        radial = q1 * math.cos(n * theta) + q2 * math.sin(n * theta)
        tangential = (-q1 * math.sin(n * theta) + q2 * math.cos(n * theta)) / n
        return radial**2 + tangential**2

    step = 2 * math.pi / points
    ring = (
        0.5
        * geometry.density
        * geometry.area
        * geometry.radius
        * step
        * sum(surface_velocity(k * step) for k in range(points))
    )
    point = 0.5 * mass_fraction * geometry.mass * surface_velocity(angle)
    return ring + point


@settings(max_examples=100, deadline=None)
@given(
    st.floats(-1.0, 1.0),
    st.floats(-1.0, 1.0),
    st.floats(0.0, 0.2),
    st.floats(-math.pi, math.pi),
)
def test_mass_matrix_gives_the_kinetic_energy_of_ring_and_point_mass(v1, v2, fraction, angle):
    velocities = np.array([v1, v2])
    matrix = point_mass_matrix(fraction, angle, mode=MACRO.mode)
    from_matrix = 0.5 * MACRO.modal_mass * velocities @ matrix @ velocities
    expected = kinetic_energy_by_quadrature(MACRO, velocities, fraction, angle)
    assert from_matrix == pytest.approx(expected, rel=1e-12, abs=1e-18)


@pytest.mark.parametrize("angle", np.linspace(0.0, math.pi, 9))
def test_added_mass_has_principal_values_mu_and_mu_over_n_squared_wherever_it_sits(angle):
    mu = point_mass_ratio(0.05)
    added = point_mass_matrix(0.05, angle) - np.eye(2)
    np.testing.assert_allclose(np.linalg.eigvalsh(added), [mu / 4, mu], rtol=1e-12)


@settings(max_examples=50, deadline=None)
@given(st.floats(0.0, 2 * math.pi), st.floats(0.0, 10.0))
def test_frequency_pair_does_not_depend_on_where_the_mass_sits(angle, rate):
    """A uniform ring is axisymmetric: moving the mass is a rotation of the coordinates."""
    at_angle = natural_frequencies(
        modal_system(CONSTANTS, rate=rate, mass_matrix=point_mass_matrix(0.025, angle))
    )
    at_zero = natural_frequencies(
        modal_system(CONSTANTS, rate=rate, mass_matrix=point_mass_matrix(0.025, 0.0))
    )
    np.testing.assert_allclose(at_angle, at_zero, rtol=1e-11)


def test_stationary_frequencies_with_a_point_mass():
    mu = point_mass_ratio(0.025)
    omega = natural_frequencies(modal_system(CONSTANTS, mass_matrix=point_mass_matrix(0.025, 0.3)))
    s = CONSTANTS.kappa1
    np.testing.assert_allclose(omega, [math.sqrt(s / (1 + mu)), math.sqrt(s / (1 + mu / 4))])


def test_mass_at_the_drive_anti_node_lowers_the_drive_resonance_more_than_at_a_node():
    zeta = 0.01

    def resonance(angle):
        mass = point_mass_matrix(0.025, angle)
        return drive_resonance(modal_system(CONSTANTS, damping_ratio=zeta, mass_matrix=mass))

    anti_node, node = resonance(0.0), resonance(math.pi / 4)
    stationary = CONSTANTS.stationary_frequency
    assert anti_node < node < stationary
    # At the anti-node the drive row decouples: (1 + mu) q1'' + 2 zeta w01 q1' + s q1 = F,
    # a single oscillator whose receptance peaks at w_n sqrt(1 - 2 zeta_eff^2).
    mu = point_mass_ratio(0.025)
    natural = math.sqrt(CONSTANTS.kappa1 / (1 + mu))
    zeta_eff = zeta / (1 + mu)
    assert anti_node == pytest.approx(natural * math.sqrt(1 - 2 * zeta_eff**2), rel=1e-9)


def test_radial_mass_at_the_sense_anti_node_is_the_thesis_mismatch():
    mu = point_mass_ratio(0.05)
    matrix = point_mass_matrix(0.05, math.pi / 4, tangential=False)
    np.testing.assert_allclose(matrix, mismatch_mass_matrix(mu), atol=1e-15)
    rate = 2 * math.pi
    point = modal_system(CONSTANTS, rate=rate, mass_matrix=matrix)
    s, p = CONSTANTS.stiffness(rate), 4 * rate**2 * CONSTANTS.gamma**2
    thesis = [1 + mu, 0.0, p + (2 + mu) * s, 0.0, s**2]
    np.testing.assert_allclose(point.characteristic_polynomial(), thesis, rtol=1e-14, atol=1e-12)


@pytest.mark.parametrize("fraction", [-0.01, math.nan, math.inf])
def test_bad_point_mass_fraction_is_refused(fraction):
    with pytest.raises(InputError, match="point-mass fraction"):
        point_mass_matrix(fraction, 0.0)


@pytest.mark.parametrize("angle", [math.nan, math.inf])
def test_bad_point_mass_angle_is_refused(angle):
    with pytest.raises(InputError, match="point-mass angle"):
        point_mass_matrix(0.01, angle)


@pytest.mark.parametrize("mismatch", [-1.0, -2.0, math.nan, math.inf])
def test_mismatch_of_minus_one_or_less_is_refused(mismatch):
    with pytest.raises(InputError, match=r"dm = .* must be finite and > -1"):
        mismatch_mass_matrix(mismatch)
