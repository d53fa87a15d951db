"""The world's compiled steps against its numpy steps (the exact step of stochastic.forced)."""

import math

import numpy as np
import pytest
from scipy.linalg import expm

from labgyro.ring import point_mass_matrix
from labgyro.stochastic import forced
from sim_backends.config import RigSettings
from sim_backends.world import Ring
from tests.sim_backends.conftest import WORLD_KERNELS

pytest.importorskip("labgyro.stochastic.forced_kernels")


@pytest.fixture
def ring():
    """The simulated rig's calibrated ring with a 5 % point mass, integrated at h = 0.5 ms."""
    world_ring = Ring(RigSettings())
    return forced.ForcedRing(
        world_ring.constants,
        0.01,
        5e-4,
        mass_matrix=point_mass_matrix(0.05, 0.3, mode=2),
        rate_derivative_terms=True,
    )


def shaken_inputs(steps=3000, seed=0):
    rng = np.random.default_rng(seed)
    rates = 2.0 + 0.007 * rng.standard_normal(steps)
    derivatives = 0.3 * rng.standard_normal(steps)
    forces = 1e-3 * rng.standard_normal((steps + 1, 2))
    return rates, derivatives, forces


@pytest.fixture(autouse=True)
def compiled_from_the_first_step(monkeypatch):
    monkeypatch.setattr(forced, "COMPILE_AFTER_STEPS", -1)
    monkeypatch.setattr(forced, "_warm", set(WORLD_KERNELS))


def test_past_the_threshold_the_kernel_compiles_in_the_background_and_numpy_steps_meanwhile(
    ring, monkeypatch
):
    import time

    monkeypatch.setattr(forced, "_warm", set())
    monkeypatch.setattr(forced, "_warming", set())
    rates, derivatives, forces = shaken_inputs(steps=50)
    start = np.array([1e-5, 1e-3, 2e-6, -1e-4])
    first = ring._compiled_varying(start, rates, derivatives, forces)
    assert first is None  # the caller steps in numpy; a thread compiles
    deadline = time.monotonic() + 120.0
    while "propagate_varying" not in forced._warm and time.monotonic() < deadline:
        time.sleep(0.05)
    assert ring._compiled_varying(start, rates, derivatives, forces) is forced._compiled_steps()


@pytest.mark.parametrize(
    ("step", "seed", "tolerance"),
    [(5e-4, 0, 1e-12), (0.02, 4, 1e-11)],
    ids=["0.5 ms: the series alone", "20 ms: the series at h / 2^s, doubled"],
)
def test_compiled_varying_rate_steps_equal_the_numpy_exact_steps(
    ring, monkeypatch, step, seed, tolerance
):
    import dataclasses

    ring = dataclasses.replace(ring, step=step)
    rates, derivatives, forces = shaken_inputs(steps=3000 if step < 1e-3 else 400, seed=seed)
    *_, scale = ring.kernel_arrays()
    balanced = scale[:, None] * ring.drift(rates[:1], derivatives[:1])[0] / scale * step
    doubled = np.abs(balanced).sum(axis=0).max() > 0.25
    assert doubled == (step > 1e-3)  # each case takes the branch it is named for
    start = np.array([1e-5, 1e-3, 2e-6, -1e-4])
    compiled = ring.propagate(start, rates, forces, derivatives)
    monkeypatch.setattr(forced, "compiled_after_warm_up", lambda *arguments: None)
    fallback = ring.propagate(start, rates, forces, derivatives)
    scale = np.max(np.abs(fallback), axis=0)
    np.testing.assert_allclose(compiled / scale, fallback / scale, rtol=0, atol=tolerance)


def test_one_compiled_step_is_the_exponential_of_the_augmented_matrix(ring):
    """X_1 = Phi X_0 + Gamma0 F_0 + Gamma1 F': the blocks of expm([[A h, B h, 0], [0, 0, I], 0])."""
    rate, derivative, h = 2.01, 0.25, ring.step
    drift = ring.drift(np.array([rate]), np.array([derivative]))[0]
    z = np.zeros((8, 8))
    z[:4, :4], z[:4, 4:6], z[4:6, 6:8] = drift * h, ring.input_matrix * h, np.eye(2)
    blocks = expm(z)
    forces = np.array([[0.3e-3, -0.1e-3], [0.5e-3, 0.2e-3]])
    start = np.array([1e-5, 1e-3, 2e-6, -1e-4])
    expected = (
        blocks[:4, :4] @ start
        + blocks[:4, 4:6] @ forces[0]
        + blocks[:4, 6:8] @ (forces[1] - forces[0])
    )
    # a second step at another rate forces the varying-rate path
    got = ring.propagate(start, np.array([rate, rate + 1e-3]), np.vstack([forces, forces[1:]]),
                         np.array([derivative, derivative]))[0]  # fmt: skip
    np.testing.assert_allclose(got, expected, rtol=1e-12, atol=1e-12 * math.fsum(abs(expected)))


def test_the_shakers_compiled_held_input_steps_equal_the_numpy_ones(monkeypatch):
    rng = np.random.default_rng(3)
    step, half = np.eye(2) + 0.01 * rng.standard_normal((2, 2)), 0.5 * np.eye(2)
    step_input, half_input = rng.standard_normal(2), rng.standard_normal(2)
    drive, start = rng.standard_normal(500), rng.standard_normal(2)
    middle, end = forced.held_input_midpoints(step, step_input, half, half_input, drive, start)
    monkeypatch.setattr(forced, "compiled_after_warm_up", lambda *arguments: None)
    expected_middle, expected_end = forced.held_input_midpoints(
        step, step_input, half, half_input, drive, start
    )
    np.testing.assert_allclose(middle, expected_middle, rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(end, expected_end, rtol=1e-10, atol=1e-12)
    x = start  # and the first midpoints by hand
    for k in range(3):
        np.testing.assert_allclose(middle[k], half @ x + half_input * drive[k], rtol=1e-14)
        x = step @ x + step_input * drive[k]


def scripted_world(seed=11):
    """Three noisy, non-linear probes, a point mass, a ramp, a sweep and the shaker's modes."""
    from sim_backends.config import ProbeSettings, RingSettings
    from sim_backends.world import SweepKind, World

    probes = (
        ProbeSettings("antinode", 0.0, nonlinearity=40.0, offset=0.02),
        ProbeSettings("node", math.pi / 4),
        ProbeSettings("between", math.pi / 8, nonlinearity=-25.0, offset=-0.01),
    )
    ring = RingSettings(point_mass_fraction=0.02, point_mass_angle=0.4, damping_ratio=0.02)
    world = World(RigSettings(probes=probes, ring=ring, seed=seed))
    steps = [
        lambda: (world.generator.sine(10.4, 1.0), world.table.servo_on()),
        lambda: world.table.jog(1.5),  # a ramp inside the next blocks
        lambda: world.shaker.white_noise(0.5),
        lambda: world.generator.set_sweep(SweepKind.LINEAR, 9.0, 12.0, 0.1, continuous=True),
        lambda: world.shaker.sine(30.0, 0.3),
        lambda: (world.shaker.off(), world.table.stop()),  # the beam rings down
    ]
    return world, steps


def run_script(world, steps):
    blocks = []
    for command in steps:
        command()
        for count in (100, 37, 1, 5000):  # 5000 spans two chunks
            blocks.append(world.advance_samples(count).volts)
    return np.vstack(blocks), world.ring.state


def test_the_worlds_compiled_blocks_are_its_numpy_blocks(monkeypatch):
    """Same seed, same commands: the probes' volts and the ring agree to 1e-12 of their range."""

    def numpy_steps_refused(*arguments, **keywords):
        raise AssertionError("the compiled world stepped the ring in numpy")

    with monkeypatch.context() as inside:
        inside.setattr(forced.ForcedRing, "propagate", numpy_steps_refused)
        compiled, compiled_state = run_script(*scripted_world())
    monkeypatch.setattr(forced, "compiled_after_warm_up", lambda *arguments: None)
    expected, expected_state = run_script(*scripted_world())
    assert compiled.shape == expected.shape == (6 * 5138, 4)
    assert np.ptp(expected[:, 1]) > 10.0 * 0.001  # the node moves: rotation and the mass
    scale = np.ptp(expected, axis=0)
    np.testing.assert_allclose(compiled / scale, expected / scale, rtol=0, atol=1e-12)
    np.testing.assert_allclose(compiled_state, expected_state, rtol=1e-10)


def test_the_compiled_world_repeats_itself_from_a_seed_and_not_from_another():
    first, _ = run_script(*scripted_world(seed=5))
    again, _ = run_script(*scripted_world(seed=5))
    other, _ = run_script(*scripted_world(seed=6))
    np.testing.assert_array_equal(first, again)
    assert not np.allclose(first[:, :3], other[:, :3])


def test_the_world_hands_its_kernel_c_contiguous_arrays_only():
    """Ramps give strided rates; a new layout would compile on the DAQ's thread, for seconds."""
    from numba.core import types

    from labgyro.stochastic import forced_kernels

    run_script(*scripted_world())  # a jog's ramp, the shaker's modes, blocks of every length

    def arrays(kinds):
        for kind in kinds:
            if isinstance(kind, types.BaseTuple):
                yield from arrays(kind.types)
            elif isinstance(kind, types.Array):
                yield kind

    signatures = forced_kernels.propagate_sampled.signatures
    assert signatures
    layouts = {kind.layout for signature in signatures for kind in arrays(signature)}
    assert layouts == {"C"}, signatures
