"""Ensembles: batching, reproducibility, bounded memory, divergence, progress, abort, bad input."""

import math

import numpy as np
import pytest

from labgyro.errors import InputError
from labgyro.ring import mismatch_mass_matrix
from labgyro.stochastic import BrownianMotion, ConstantRate, RingSDE, ThesisRamp, simulate
from labgyro.stochastic.simulate import CHUNK_STEPS

from .conftest import UNIT_RING

COMMON = {"duration": 4.0, "steps": 2000, "initial_state": (1, 0, 0, 0)}


def sde(zeta=0.05, mu0=0.3, **options):
    options.setdefault("profile", ThesisRamp(0.3, 1.0))
    return RingSDE(UNIT_RING, "ito", zeta, mu0, **options)


@pytest.mark.parametrize("scheme", ["euler", "milstein", "exponential"])
def test_parameter_sets_in_one_call_equal_separate_calls(scheme):
    zetas, mu0s = np.array([0.02, 0.05, 0.1]), np.array([0.1, 0.3, 0.0])
    batch = simulate(sde(zetas, mu0s), scheme=scheme, paths=5, seed=3, **COMMON)
    for index, (zeta, mu0) in enumerate(zip(zetas, mu0s, strict=True)):
        alone = simulate(sde(zeta, mu0), scheme=scheme, paths=5, seed=3, **COMMON)
        np.testing.assert_allclose(batch.final_state[index], alone.final_state[0], rtol=1e-12)


def test_a_path_does_not_depend_on_how_many_paths_run_with_it():
    few = simulate(sde(), scheme="milstein", paths=2, seed=9, **COMMON)
    many = simulate(sde(), scheme="milstein", paths=50, seed=9, **COMMON)
    np.testing.assert_array_equal(few.final_state[0], many.final_state[0, :2])
    other_seed = simulate(sde(), scheme="milstein", paths=2, seed=10, **COMMON)
    assert not np.allclose(other_seed.final_state, few.final_state)


def test_brownian_increments_do_not_depend_on_chunking_and_refine_consistently():
    whole = BrownianMotion(4, 3).increments(300, 0.01)
    first = BrownianMotion(4, 3)
    parts = np.concatenate([first.increments(100, 0.01), first.increments(200, 0.01)], axis=1)
    np.testing.assert_array_equal(parts, whole)
    coarse = BrownianMotion(4, 3, refinement=3).increments(100, 0.03)
    np.testing.assert_allclose(coarse, whole.reshape(3, 100, 3).sum(axis=2), rtol=1e-12)


def test_every_scheme_sees_the_same_brownian_path():
    """With no drift error to speak of, all three schemes end close together on one path."""
    results = [
        simulate(
            sde(), scheme=s, paths=3, seed=2, duration=4.0, steps=40000, initial_state=(1, 0, 0, 0)
        )
        for s in ["euler", "milstein", "exponential"]
    ]
    spread = np.abs(results[0].final_state - results[2].final_state).max()
    assert spread < 0.05
    other_path = simulate(
        sde(),
        scheme="exponential",
        paths=3,
        seed=8,
        duration=4.0,
        steps=4000,
        initial_state=(1, 0, 0, 0),
    )
    assert np.abs(other_path.final_state - results[2].final_state).max() > 10 * spread


def test_memory_is_bounded_by_the_records_kept():
    result = simulate(sde(), scheme="milstein", paths=4, records=10, **COMMON)
    assert result.states.shape == (1, 4, 11, 4)
    assert result.times[-1] == pytest.approx(4.0)
    summary = simulate(sde(), scheme="milstein", paths=4, records=10, keep="summary", **COMMON)
    assert summary.states is None
    np.testing.assert_array_equal(summary.final_state, result.final_state)
    everything = simulate(sde(), scheme="milstein", paths=1, keep="all", **COMMON)
    assert everything.states.shape == (1, 1, 2001, 4)
    with pytest.raises(InputError, match="GiB"):
        simulate(sde(), scheme="milstein", paths=100000, keep="all", duration=1.0, steps=100000)


def test_divergence_is_reported_with_the_time_of_the_first_non_finite_state():
    """Euler with w0 dt = 2 grows by sqrt(5) per step: its energy overflows after 442 steps."""
    unstable = RingSDE(UNIT_RING, "ito", 0.0, 0.0, profile=ConstantRate(0.0))
    result = simulate(
        unstable, scheme="euler", duration=4000.0, steps=2000, initial_state=(1, 0, 0, 0)
    )
    x, first_bad = np.array([1.0, 0.0]), None
    with np.errstate(over="ignore", invalid="ignore"):
        for step in range(1, 2001):
            x = np.array([x[0] + 2.0 * x[1], x[1] - 2.0 * x[0]])
            if not np.isfinite(x[0] ** 2 + x[1] ** 2):  # w0 = 1: the energy norm squared
                first_bad = step
                break
    assert first_bad == 442
    assert result.diverged_at[0, 0] == pytest.approx(first_bad * 2.0)
    assert np.all(np.isnan(result.final_state))
    assert np.isnan(result.growth_rate()[0, 0])
    stable = simulate(
        unstable, scheme="exponential", duration=4000.0, steps=2000, initial_state=(1, 0, 0, 0)
    )
    assert np.isnan(stable.diverged_at[0, 0])


def test_progress_is_reported_and_abort_keeps_what_was_computed():
    seen = []
    result = simulate(
        sde(),
        scheme="milstein",
        paths=2,
        progress=lambda done, total: seen.append((done, total)),
        abort=lambda: len(seen) >= 3,
        records=2000,
        **COMMON,
    )
    chunk = CHUNK_STEPS
    assert seen == [(chunk, 2000), (2 * chunk, 2000), (3 * chunk, 2000)]
    assert result.aborted and result.completed_steps == 3 * chunk
    assert result.times[-1] <= 3 * chunk * result.dt
    full = simulate(sde(), scheme="milstein", paths=2, records=2000, **COMMON)
    kept = result.states[0, :, -1]
    np.testing.assert_array_equal(kept, full.states[0, :, len(result.times) - 1])


def test_mass_mismatch_changes_the_drift_and_the_diffusion():
    frequencies = {"damping_frequencies": (1.0, 1.0)}
    uniform = sde(**frequencies)
    mismatched = sde(mass_matrix=mismatch_mass_matrix(0.1), **frequencies)
    np.testing.assert_allclose(
        mismatched.drift(2.0)[0][3], uniform.drift(2.0)[0][3] / 1.1, rtol=1e-12
    )
    np.testing.assert_allclose(
        mismatched.diffusion(2.0)[0][3], uniform.diffusion(2.0)[0][3] / 1.1, rtol=1e-12
    )


def test_rate_derivative_terms_enter_only_when_asked():
    ramp = ThesisRamp(0.3, 1.0)
    plain, kept = sde(profile=ramp), sde(profile=ramp, rate_derivative_terms=True)
    _, derivative = ramp(np.array(0.5))
    difference = kept.drift(0.5)[0] - plain.drift(0.5)[0]
    expected = np.zeros((4, 4))
    expected[1, 2], expected[3, 0] = derivative * 0.8, -derivative * 0.8
    np.testing.assert_allclose(difference, expected, atol=1e-15)


def test_stratonovich_drift_is_ito_drift_plus_half_b_squared():
    ito, strat = sde(), RingSDE(UNIT_RING, "stratonovich", 0.05, 0.3, profile=ThesisRamp(0.3, 1.0))
    b = ito.diffusion(2.0)[0]
    np.testing.assert_allclose(strat.drift(2.0)[0], ito.drift(2.0)[0] + 0.5 * b @ b, rtol=1e-14)
    assert strat.interpretation == "stratonovich"


@pytest.mark.parametrize(
    "call, message",
    [
        (
            lambda: simulate(sde(), scheme="milstein", duration=0.0, steps=10),
            "duration 0.0 s must be > 0",
        ),
        (lambda: simulate(sde(), scheme="milstein", duration=math.nan, steps=10), "duration nan"),
        (lambda: simulate(sde(), scheme="milstein", duration=1.0, steps=0), "steps 0"),
        (lambda: simulate(sde(), scheme="rk4", duration=1.0, steps=100), "unknown scheme 'rk4'"),
        (lambda: simulate(sde(), scheme="euler", duration=4.0, steps=20), "rate ramp with only"),
        (lambda: simulate(sde(), scheme="euler", duration=4.0, steps=100, paths=0), "paths 0"),
        (
            lambda: simulate(sde(), scheme="euler", duration=4.0, steps=100, initial_state=(1, 0)),
            "initial state",
        ),
        (lambda: sde(zeta=-0.01), "damping ratio -0.01 must be finite and >= 0"),
        (lambda: sde(mu0=-5.0), "intensity mu0 -5.0 must be finite and >= 0"),
        (lambda: sde(mu0=math.inf), "intensity mu0 inf"),
        (lambda: sde(zeta=[0.1, 0.2], mu0=[1.0, 2.0, 3.0]), "do not pair up"),
        (lambda: RingSDE(UNIT_RING, "physical", 0.1, 1.0), "unknown noise interpretation"),
        (lambda: ThesisRamp(2 * math.pi, 0.0), "ramp time 0.0 s must be > 0"),
        (lambda: ConstantRate(math.inf), "constant rate inf"),
    ],
)
def test_bad_input_is_refused_with_a_clear_message(call, message):
    with pytest.raises(InputError) as raised:
        call()
    assert message in str(raised.value)
