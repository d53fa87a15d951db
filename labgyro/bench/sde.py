"""``labgyro bench sde``: speed and accuracy of the SDE integrators on the thesis problem.

Speed: path-steps per second of each scheme on batches of the thesis's run (MEMS ring,
ramp to 2 pi rad/s over 5 ms, T = 9 ms, dt = 6e-8 s), random numbers included, next to a
straight per-step Python port of the MATLAB loop of Appendix B.2 (one path, matrices
rebuilt every step, as the MATLAB does). Measured on one core where the platform can
pin the process.

Accuracy: on the same Brownian paths, against a reference (the exponential scheme at four
times the thesis's steps), the error of the growth rate (what decides stability) and of
the final state, for Milstein at the thesis's 150 000 steps and for the exponential
scheme at 10 and 100 times fewer steps.
"""

import os
from collections.abc import Callable, Iterator
from contextlib import contextmanager

import numpy as np

from labgyro.bench import BenchmarkResult, best_time
from labgyro.bench.thesis_port import thesis_loop
from labgyro.ring import preset, ring_constants
from labgyro.stochastic import BrownianMotion, RingSDE, simulate

THESIS_DURATION, THESIS_STEPS = 0.009, 150_000
ZETA, MU0 = 0.05, 120.0


def run(progress: Callable[[str], None] | None = None) -> list[BenchmarkResult]:
    """All SDE benchmarks; ``progress`` is told the name of each as it starts."""
    say = progress or (lambda name: None)
    with _one_core():
        say("straight port of the B.2 loop")
        port_rate = _straight_port_rate(steps=3000)
        results = [
            BenchmarkResult("straight port of the B.2 loop, 1 path", port_rate, "path-steps/s")
        ]
        for scheme, sets, paths in [
            ("euler", 1, 8192),
            ("milstein", 1, 8192),
            ("milstein", 14, 1024),
            ("exponential", 1, 8192),
        ]:
            say(f"{scheme}, {sets} x {paths} paths")
            rate = _scheme_rate(scheme, sets, paths)
            label = f"{scheme}, {sets} parameter set{'s' if sets > 1 else ''} x {paths} paths"
            results.append(
                BenchmarkResult(label, rate, "path-steps/s", port_rate, rate / port_rate)
            )
    say("accuracy at equal and fewer steps")
    results += _accuracy()
    return results


def thesis_sde(sets: int = 1) -> RingSDE:
    """The thesis's problem (Appendix B.2 set-up) for ``sets`` copies of (zeta, mu0)."""
    constants = ring_constants(preset("mems"))
    return RingSDE(constants, "ito", np.full(sets, ZETA), np.full(sets, MU0))


def _scheme_rate(scheme: str, sets: int, paths: int, steps: int = 15_360) -> float:
    sde = thesis_sde(sets)
    duration = THESIS_DURATION * steps / THESIS_STEPS

    def go() -> None:
        simulate(
            sde,
            scheme=scheme,
            duration=duration,
            steps=steps,
            paths=paths,
            keep="summary",
            records=16,
        )

    return sets * paths * steps / best_time(go, repeat=2)


def _straight_port_rate(steps: int) -> float:
    """Path-steps/s of the MATLAB loop of B.2 written step by step in Python."""
    sde = thesis_sde()
    increments = BrownianMotion(0, 1).increments(steps, THESIS_DURATION / THESIS_STEPS)[0]
    duration = THESIS_DURATION * steps / THESIS_STEPS

    def go() -> None:
        thesis_loop(
            sde.constants, "milstein", ZETA, MU0, duration, increments, sde.damping_frequencies
        )

    return steps / best_time(go, repeat=2)


def _accuracy(paths: int = 8) -> list[BenchmarkResult]:
    """Errors of Milstein at the thesis's step and of the exponential scheme at fewer steps."""
    sde = thesis_sde()
    refinement = 4
    reference = _run(sde, "exponential", THESIS_STEPS * refinement, 1, paths)

    def errors(scheme: str, steps: int) -> tuple[float, float]:
        result = _run(sde, scheme, steps, THESIS_STEPS * refinement // steps, paths)
        growth = np.mean(np.abs(result.growth_rate() - reference.growth_rate()))
        state = np.linalg.norm(result.final_state - reference.final_state, axis=-1)
        return float(growth), float(np.mean(state / np.linalg.norm(reference.final_state, axis=-1)))

    growth_m, state_m = errors("milstein", THESIS_STEPS)
    results = [
        BenchmarkResult(f"milstein at {THESIS_STEPS} steps: growth-rate error", growth_m, "1/s"),
        BenchmarkResult(f"milstein at {THESIS_STEPS} steps: relative error of X(T)", state_m, ""),
    ]
    for steps in (THESIS_STEPS // 10, THESIS_STEPS // 100):
        growth, state = errors("exponential", steps)
        results += [
            BenchmarkResult(
                f"exponential at {steps} steps: growth-rate error",
                growth,
                "1/s",
                growth_m,
                growth_m / growth,
            ),
            BenchmarkResult(
                f"exponential at {steps} steps: relative error of X(T)",
                state,
                "",
                state_m,
                state_m / state,
            ),
        ]
    return results


def _run(sde: RingSDE, scheme: str, steps: int, refinement: int, paths: int):
    noise = BrownianMotion(1, paths, refinement=refinement)
    return simulate(
        sde,
        scheme=scheme,
        duration=THESIS_DURATION,
        steps=steps,
        paths=paths,
        noise=noise,
        keep="summary",
        records=500,
    )


@contextmanager
def _one_core() -> Iterator[None]:
    pin = getattr(os, "sched_setaffinity", None)
    if pin is None:
        yield
        return
    before = os.sched_getaffinity(0)
    pin(0, {min(before)})
    try:
        yield
    finally:
        pin(0, before)
