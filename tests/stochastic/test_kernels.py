"""Compiled kernels: their generator, reproducibility, the numpy fallback, and the moment oracle."""

import importlib
import os
import sys

import numpy as np
import pytest
from scipy import stats

from labgyro.errors import InputError
from labgyro.stochastic import (
    BrownianMotion,
    ConstantRate,
    RingSDE,
    ThesisRamp,
    second_moment,
    simulate,
)
from labgyro.stochastic.engines import KernelNoise, resolve, threads

from .conftest import UNIT_RING

kernels = pytest.importorskip("labgyro.stochastic.kernels")
simulate_module = importlib.import_module("labgyro.stochastic.simulate")

SCHEMES = ["euler", "milstein", "exponential"]
START = (1.0, 0.0, 0.0, 0.0)


def ramp_sde(zeta=0.05, mu0=0.3):
    return RingSDE(UNIT_RING, "ito", zeta, mu0, profile=ThesisRamp(0.3, 1.0))


def run(scheme="milstein", paths=4, engine="compiled", **options):
    options.setdefault("duration", 3.0)
    options.setdefault("steps", 1500)
    return simulate(
        ramp_sde(), scheme=scheme, paths=paths, initial_state=START, engine=engine, **options
    )


def test_the_kernels_normals_are_standard_normal():
    draws = KernelNoise(seed=5, paths=64).standard_normals(4000).ravel()  # 256000 draws
    assert stats.kstest(draws, "norm").pvalue > 1e-4
    n = draws.size
    assert abs(draws.mean()) < 5 / np.sqrt(n)
    assert abs(draws.var() - 1.0) < 5 * np.sqrt(2 / n)
    assert abs(stats.kurtosis(draws)) < 5 * np.sqrt(24 / n)
    # the ziggurat's tail beyond R = 3.4426 has its share of the mass
    tail = np.mean(np.abs(draws) > kernels._ZIG_R)
    expected = 2 * stats.norm.sf(kernels._ZIG_R)
    assert abs(tail - expected) < 5 * np.sqrt(expected / n)


def test_the_polynomial_sine_and_cosine_match_the_math_library():
    angles = np.concatenate([np.linspace(-50, 50, 200_001), [0.0, 1e-300, kernels.LARGEST_ANGLE]])
    sines, cosines = kernels.sincos(angles)
    ulps = 4e-16 * np.maximum(1.0, np.abs(angles) / 50)  # the reduction's error grows with |x|
    assert np.all(np.abs(sines - np.sin(angles)) <= ulps)
    assert np.all(np.abs(cosines - np.cos(angles)) <= ulps)


@pytest.mark.parametrize("seed", [0, 7, 2**32 - 1, 2**32, 2**40 + 5, 2**130 + 12345])
@pytest.mark.parametrize("first", [0, 123_456, 2**32 - 3])
def test_the_seed_states_are_numpys_seed_sequence_children(seed, first):
    """All paths at once, the same words as SeedSequence(seed, spawn_key=(i,)) one by one."""
    got = kernels.seed_states(seed, first, 40)
    for row, index in enumerate(range(first, first + 40)):
        child = np.random.SeedSequence(seed, spawn_key=(index,))
        np.testing.assert_array_equal(got[row], child.generate_state(4, np.uint64))


def test_a_negative_seed_is_refused_as_numpy_refuses_it():
    with pytest.raises(ValueError, match="negative"):
        kernels.seed_states(-1, 0, 4)


def _cpu_ticks_by_thread() -> dict[str, int]:
    """User + system clock ticks of each thread of this process (Linux /proc)."""
    ticks = {}
    for thread in os.listdir("/proc/self/task"):
        with open(f"/proc/self/task/{thread}/stat") as stat:
            fields = stat.read().rsplit(")", 1)[1].split()
        ticks[thread] = int(fields[11]) + int(fields[12])
    return ticks


@pytest.mark.skipif(not os.path.isdir("/proc/self/task"), reason="needs Linux's /proc")
def test_on_two_threads_the_parallel_kernel_works_on_both():
    """Its own compilation, not the serial kernel's cache entry (which ran on one thread)."""
    import numba

    if numba.config.NUMBA_NUM_THREADS < 2:
        pytest.skip("numba has one thread here")
    run(paths=8 * kernels.TILE_PATHS, steps=200)  # compiled or loaded before counting
    with threads(2):
        run(paths=8 * kernels.TILE_PATHS, steps=200)
        before = _cpu_ticks_by_thread()
        run(paths=8 * kernels.TILE_PATHS, steps=40_000, duration=3.0)  # about 0.5 s a core
        after = _cpu_ticks_by_thread()
    worked = [thread for thread in after if after[thread] - before.get(thread, 0) >= 5]
    assert len(worked) >= 2, (before, after)


@pytest.mark.parametrize("scheme", SCHEMES)
def test_a_path_is_the_same_whatever_the_batch_tiles_threads_and_chunks(scheme, monkeypatch):
    tile = kernels.TILE_PATHS
    many = run(scheme, paths=2 * tile + 10, seed=7)
    few = run(scheme, paths=3, seed=7)
    np.testing.assert_array_equal(few.final_state, many.final_state[:, :3])
    # path tile + 5 sits in a full second tile in one run and in a 6-path tile in the other
    short = run(scheme, paths=tile + 6, seed=7)
    np.testing.assert_array_equal(short.final_state[:, tile + 5], many.final_state[:, tile + 5])
    with threads(1):
        one_thread = run(scheme, paths=2 * tile + 10, seed=7)
    np.testing.assert_array_equal(one_thread.final_state, many.final_state)
    monkeypatch.setattr(simulate_module, "CHUNK_STEPS", 97)
    rechunked = run(scheme, paths=3, seed=7)
    np.testing.assert_array_equal(rechunked.final_state, few.final_state)
    np.testing.assert_array_equal(rechunked.log_energy_norm, few.log_energy_norm)
    assert not np.allclose(run(scheme, paths=3, seed=8).final_state, few.final_state)


@pytest.mark.parametrize("scheme", SCHEMES)
def test_on_one_brownian_path_compiled_and_numpy_agree(scheme):
    """Through the ramp (a new matrix every step) and after it, with the same increments."""
    compiled, fallback = (
        run(scheme, paths=5, engine=engine, noise=BrownianMotion(3, 5), keep="decimated")
        for engine in ("compiled", "numpy")
    )
    assert (compiled.engine, fallback.engine) == ("compiled", "numpy")
    np.testing.assert_allclose(compiled.states, fallback.states, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(compiled.second_moment, fallback.second_moment, rtol=1e-9)


def test_both_engines_find_the_same_divergence_step_on_one_path():
    sde = RingSDE(UNIT_RING, "ito", 0.0, 1.5, profile=ThesisRamp(0.3, 1.0))
    options = {"duration": 400.0, "steps": 4000, "paths": 6, "initial_state": START}
    results = [
        simulate(
            sde, scheme="euler", noise=BrownianMotion(2, 6), engine=engine, **options
        )
        for engine in ("compiled", "numpy")
    ]
    assert np.all(np.isfinite(results[0].diverged_at))
    np.testing.assert_array_equal(results[0].diverged_at, results[1].diverged_at)


@pytest.mark.parametrize("engine", ["compiled", "numpy"])
@pytest.mark.parametrize("scheme", ["milstein", "exponential"])
def test_the_ensemble_second_moment_matches_the_exact_moment_equations(scheme, engine):
    """E[q1^2] and the mean energy at T from 4000 paths against the exact Ito moments."""
    sde, paths, duration = ramp_sde(zeta=0.05, mu0=0.4), 4000, 3.0
    options = {"duration": duration, "steps": 3000, "paths": paths, "initial_state": START}
    result = simulate(
        sde, scheme=scheme, seed=11, keep="decimated", records=1, engine=engine, **options
    )
    exact = second_moment(sde, np.array([duration]), START)[0, -1]
    final = result.states[0, :, -1]  # (paths, 4)
    for values, truth in (
        (final[:, 0] ** 2, exact[0, 0]),
        ((final**2).sum(axis=1), np.trace(exact)),
    ):
        error = abs(values.mean() - truth)
        assert error < 5 * values.std(ddof=1) / np.sqrt(paths) + 0.01 * truth


def test_without_numba_auto_falls_back_to_numpy_and_compiled_says_what_is_missing(monkeypatch):
    monkeypatch.setitem(sys.modules, "numba", None)  # import numba now raises ImportError
    monkeypatch.delitem(sys.modules, "labgyro.stochastic.kernels")
    assert resolve("auto") == "numpy"
    with pytest.raises(InputError, match="numba"):
        resolve("compiled")
    result = run("milstein", paths=3, engine="auto", seed=1)
    assert result.engine == "numpy"
    alone = run("milstein", paths=3, engine="numpy", seed=1)
    np.testing.assert_array_equal(result.final_state, alone.final_state)


def test_bad_engine_and_out_of_range_rotations_are_refused():
    with pytest.raises(InputError, match="unknown engine 'gpu'"):
        run(engine="gpu")
    wild = RingSDE(UNIT_RING, "ito", 0.05, 1e9, profile=ConstantRate(0.3))
    with pytest.raises(InputError, match="compiled sine's range"):
        simulate(wild, scheme="exponential", duration=1.0, steps=10, engine="compiled")
