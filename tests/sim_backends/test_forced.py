"""The forced-ring integrator against exact solutions: receptance, free decay, a fine ODE solve."""

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.linalg import expm

from labgyro.errors import InputError
from labgyro.ring import (
    calibrate_radial_support,
    modal_system,
    point_mass_matrix,
    preset,
    ring_constants,
)
from labgyro.stochastic.forced import ForcedRing, linear_recurrence, step_flow

CONSTANTS = ring_constants(calibrate_radial_support(preset("macro"), 10.4))
W0 = math.sqrt(CONSTANTS.kappa1)
MASS = point_mass_matrix(0.05, 0.3)


def ring(step=2e-4, zeta=0.02, mass=MASS, **options):
    return ForcedRing(CONSTANTS, zeta, step, mass_matrix=mass, **options)


def system(model, rate, derivative=0.0):
    return modal_system(
        CONSTANTS,
        rate=rate,
        rate_derivative=derivative,
        damping_ratio=model.damping_ratio,
        mass_matrix=model.mass_matrix,
        damping_frequencies=model.damping_frequencies,
    )


def test_drift_is_the_first_order_matrix_of_the_modal_system():
    model = ring(rate_derivative_terms=True)
    rates, derivatives = np.array([0.0, 1.5, -4.0]), np.array([0.0, 3.0, -7.0])
    for drift, rate, derivative in zip(
        model.drift(rates, derivatives), rates, derivatives, strict=True
    ):
        expected = system(model, rate, derivative).first_order_matrix()
        np.testing.assert_allclose(drift, expected, rtol=1e-14, atol=1e-12)


@pytest.mark.parametrize("step", [1e-3, 0.5])
def test_step_flow_is_the_augmented_matrix_exponential(step):
    drift = ring().drift(np.array([0.5, 3.0]))
    inputs = ring().input_matrix
    augmented = np.zeros((2, 8, 8))
    augmented[:, :4, :4], augmented[:, :4, 4:6], augmented[:, 4:6, 6:8] = drift, inputs, np.eye(2)
    exact = expm(augmented * step)
    scale = np.array([W0, 1.0, W0, 1.0])
    for ours, block in zip(
        step_flow(drift, inputs, step, scale), (slice(0, 4), slice(4, 6), slice(6, 8)), strict=True
    ):
        reference = exact[:, :4, block]
        assert np.max(np.abs(ours - reference)) < 1e-12 * np.max(np.abs(reference))


def test_linear_recurrence_is_the_step_by_step_loop():
    rng = np.random.default_rng(3)
    matrices, inputs, start = (
        0.3 * rng.standard_normal((37, 3, 3)),
        rng.standard_normal((37, 3)),
        rng.standard_normal(3),
    )
    for constant in (True, False):
        used = matrices[0] if constant else matrices
        state, expected = start, []
        for k in range(37):
            state = (used if constant else used[k]) @ state + inputs[k]
            expected.append(state)
        np.testing.assert_allclose(linear_recurrence(used, inputs, start), expected, rtol=1e-12)


@pytest.mark.parametrize("rate", [0.0, 2.5])
def test_sinusoidal_steady_state_is_the_receptance(rate):
    model = ring()
    frequency = 2 * math.pi * 10.2
    steps = round(20.0 / model.step)
    times = model.step * np.arange(steps + 1)
    forces = np.column_stack([np.cos(frequency * times), 0.4 * np.sin(frequency * times)])
    states = model.propagate(np.zeros(4), np.full(steps, rate), forces)
    tail = times[1:] > 15.0
    phasor = np.exp(-1j * frequency * times[1:][tail])
    measured = 2.0 * np.mean(states[tail][:, 0::2] * phasor[:, None], axis=0)
    force = np.array([1.0, -0.4j])
    expected = system(model, rate).receptance(frequency) @ force
    np.testing.assert_allclose(measured, expected, rtol=5e-5)


def test_free_decay_of_the_stationary_ring_is_the_damped_oscillator():
    zeta = 0.01
    model = ring(step=1e-3, zeta=zeta, mass=np.eye(2))
    steps = 5000
    states = model.propagate(
        np.array([1e-4, 0.0, 0.0, 0.0]), np.zeros(steps), np.zeros((steps + 1, 2))
    )
    t = model.step * np.arange(1, steps + 1)
    damped = W0 * math.sqrt(1.0 - zeta**2)
    exact = (
        1e-4
        * np.exp(-zeta * W0 * t)
        * (np.cos(damped * t) + zeta / math.sqrt(1.0 - zeta**2) * np.sin(damped * t))
    )
    np.testing.assert_allclose(states[:, 0], exact, atol=1e-13)
    np.testing.assert_array_equal(states[:, 2], 0.0)


def test_ramping_rate_with_the_euler_force_matches_a_fine_ode_solution():
    model = ring(step=1e-4, rate_derivative_terms=True)
    steps, h = 20000, model.step
    acceleration, frequency = 3.0, 2 * math.pi * 10.0

    def force(t):
        return np.array([np.sin(frequency * t), 0.0 * t])

    def rhs(t, x):
        rate = acceleration * t
        return system(
            model, rate, acceleration
        ).first_order_matrix() @ x + model.input_matrix @ force(t)

    reference = solve_ivp(
        rhs,
        (0.0, steps * h),
        np.zeros(4),
        method="DOP853",
        rtol=1e-11,
        atol=1e-16,
        dense_output=True,
    )
    middles = h * (np.arange(steps) + 0.5)
    times = h * np.arange(steps + 1)
    states = model.propagate(
        np.zeros(4), acceleration * middles, force(times).T, np.full(steps, acceleration)
    )
    expected = reference.sol(times[1:]).T
    scale = np.max(np.abs(expected[:, 0]))
    assert np.max(np.abs(states[:, 0::2] - expected[:, 0::2])) < 1e-5 * scale


def test_bad_inputs_are_refused():
    with pytest.raises(InputError, match=r"integration step -1.0 s must be > 0"):
        ring(step=-1.0)
    with pytest.raises(InputError, match="forces of shape"):
        ring().propagate(np.zeros(4), np.zeros(3), np.zeros((3, 2)))
    with pytest.raises(InputError, match="initial state"):
        ring().propagate(np.zeros(3), np.zeros(3), np.zeros((4, 2)))
    with pytest.raises(InputError, match="must be finite"):
        ring().propagate(np.zeros(4), np.array([np.nan]), np.zeros((2, 2)))
