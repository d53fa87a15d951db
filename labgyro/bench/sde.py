"""``labgyro bench sde``: speed and cost per answer of the SDE integrators on the thesis problem.

Speed: path-steps per second on batches of the thesis's run (MEMS ring, ramp to 2 pi rad/s
over 5 ms, dt = 6e-8 s, zeta = 0.05, mu0 = 120), random numbers included, one core. The
main baseline is the B.2 loop vectorised over the same paths in numpy as a MATLAB-minded
user writes it (:func:`~labgyro.bench.thesis_port.vectorised_thesis_loop`); the one-path
port of the loop is a second row. The compiled kernels draw their numbers inside the
kernel; labgyro's numpy engine is the fallback and the exponential scheme's own baseline.
Two cores are compared with one. Every speed case is measured once in each of three
rounds that take the cases in turn, and the best of each counts: on a shared machine a
baseline and its rival then see the same spells of load.

Cost per answer: the thesis problem at zeta = 0.03, mu0 = 65; the answer is the growth
rate after the ramp of 4 paths, its error the mean over the paths of the difference to a
converged fine run (the exponential scheme at 600 000 steps) on the same Brownian paths.
For Milstein and the exponential scheme: the fewest steps (of those tried) with an error
below 10 1/s, and the wall time of a run at that step (compiled, one core). The peer
library (:mod:`labgyro.bench.peers`) is timed at that step count's cost per step. And the
full ``labgyro stability --criterion thesis`` map over the 14 damping ratios, on two
cores, compiled and numpy.
"""

import contextlib
import math
import time
from collections.abc import Callable, Iterator

import numpy as np

from labgyro.bench import BenchmarkResult, best_time, one_core, peers
from labgyro.bench.thesis_port import thesis_loop, vectorised_thesis_loop
from labgyro.ring import preset, ring_constants
from labgyro.stochastic import BrownianMotion, RingSDE, simulate
from labgyro.stochastic.engines import resolve, threads
from labgyro.stochastic.thresholds import THESIS_ZETAS, ThresholdProblem, threshold_map

THESIS_DURATION, THESIS_STEPS = 0.009, 150_000
THESIS_DT = THESIS_DURATION / THESIS_STEPS
ZETA, MU0 = 0.05, 120.0
PATHS, STEPS = 8192, 15_360  # the compiled runs; the numpy ones take a tenth of the steps
ANSWER_ZETA, ANSWER_MU0, ANSWER_PATHS, TOLERANCE = 0.03, 65.0, 4, 10.0
#: Milstein's steps tried are THESIS_STEPS times these; the finest grid is the last.
MILSTEIN_FACTORS = (1, 16, 64, 128)
EXPONENTIAL_STEPS = (150, 300, 600, 1200, 2400)
REFERENCE_STEPS = 600_000


def run(progress: Callable[[str], None] | None = None) -> list[BenchmarkResult]:
    """All SDE benchmarks; ``progress`` is told the name of each as it starts."""
    say = progress or (lambda name: None)
    compiled = resolve("auto") == "compiled"
    if compiled:
        say("compiling the kernels")
        for scheme in ("euler", "milstein", "exponential"):
            _labgyro_rate(scheme, "compiled", 1, 8, steps=600)
    rate = _speeds(compiled, say)
    loop = {s: rate[f"loop {s}"] for s in ("milstein", "euler")}
    results = [
        BenchmarkResult(f"vectorised numpy B.2 loop, {s}, {PATHS} paths", value, "path-steps/s")
        for s, value in loop.items()
    ]
    results.append(_against("one-path Python port of the B.2 loop, milstein", rate["port"], loop))
    for scheme in ("milstein", "exponential"):
        label = f"labgyro numpy engine, {scheme}, {PATHS} paths"
        results.append(_against(label, rate[f"numpy {scheme}"], loop))
    if compiled:
        for scheme, sets, paths in COMPILED_CASES:
            label = f"compiled {scheme}, {sets} set{'s' if sets > 1 else ''} x {paths} paths"
            baseline = "euler" if scheme == "euler" else "milstein"
            results.append(_against(label + ", one core", rate[label], loop, baseline))
        one_core = {s: rate[f"compiled {s}, 1 set x {PATHS} paths"] for s in _SCHEMES}
        results += [
            BenchmarkResult(
                f"compiled exponential, {PATHS} paths, one core",
                one_core["exponential"],
                "path-steps/s",
                rate["numpy exponential"],
                one_core["exponential"] / rate["numpy exponential"],
                against="labgyro numpy engine, exponential",
            ),
            BenchmarkResult(
                f"compiled milstein, {PATHS} paths, two cores",
                rate["two cores"],
                "path-steps/s",
                one_core["milstein"],
                rate["two cores"] / one_core["milstein"],
                against="compiled milstein, one core",
            ),
        ]
    results += _peer_rates(loop, say)
    say("cost per answer at zeta = 0.03")
    results += _time_to_answer(say)
    say("labgyro stability --criterion thesis, 14 damping ratios, two cores")
    results += _stability_map()
    return results


_SCHEMES = ("euler", "milstein", "exponential")
COMPILED_CASES = [(s, 1, PATHS) for s in _SCHEMES] + [("milstein", 14, PATHS // 8)]
#: Rounds of the speed cases, each taken in turn in every round (the best of each counts),
#: so that a baseline and its rival see the same load on a shared machine.
ROUNDS = 3


def _speeds(compiled: bool, say) -> dict[str, float]:
    """The best path-steps/s of every speed case over ROUNDS interleaved rounds."""
    cases: dict[str, tuple[bool, Callable[[], float]]] = {
        f"loop {s}": (True, lambda s=s: _vectorised_loop_rate(s)) for s in ("milstein", "euler")
    }
    cases["port"] = (True, lambda: _straight_port_rate(steps=3000))
    for s in ("milstein", "exponential"):
        cases[f"numpy {s}"] = (True, lambda s=s: _labgyro_rate(s, "numpy", 1, PATHS, STEPS // 10))
    if compiled:
        for scheme, sets, paths in COMPILED_CASES:
            label = f"compiled {scheme}, {sets} set{'s' if sets > 1 else ''} x {paths} paths"
            cases[label] = (True, lambda a=(scheme, "compiled", sets, paths): _labgyro_rate(*a))
        cases["two cores"] = (False, lambda: _labgyro_rate("milstein", "compiled", 1, PATHS))
    best: dict[str, float] = {}
    for round_ in range(1, ROUNDS + 1):
        for name, (pinned, measure) in cases.items():
            say(f"round {round_} of {ROUNDS}: {name}")
            with _one_core() if pinned else threads(2):
                best[name] = max(best.get(name, 0.0), measure())
    return best


def thesis_sde(sets: int = 1, zeta: float = ZETA, mu0: float = MU0) -> RingSDE:
    """The thesis's problem (Appendix B.2 set-up) for ``sets`` copies of (zeta, mu0)."""
    constants = ring_constants(preset("mems"))
    return RingSDE(constants, "ito", np.full(sets, zeta), np.full(sets, mu0))


def _against(name, value, loop, scheme="milstein") -> BenchmarkResult:
    return BenchmarkResult(
        name,
        value,
        "path-steps/s",
        loop[scheme],
        value / loop[scheme],
        against=f"vectorised numpy B.2 loop, {scheme}, {PATHS} paths",
    )


def _labgyro_rate(scheme: str, engine: str, sets: int, paths: int, steps: int = STEPS) -> float:
    sde = thesis_sde(sets)

    def go() -> None:
        simulate(
            sde,
            scheme=scheme,
            duration=THESIS_DT * steps,
            steps=steps,
            paths=paths,
            keep="summary",
            records=16,
            engine=engine,
        )

    return sets * paths * steps / best_time(go, repeat=1)


def _vectorised_loop_rate(scheme: str, steps: int = STEPS // 10) -> float:
    sde = thesis_sde()

    def go() -> None:
        vectorised_thesis_loop(
            sde.constants, scheme, ZETA, MU0, THESIS_DT * steps, steps, PATHS,
            sde.damping_frequencies,
        )  # fmt: skip

    return PATHS * steps / best_time(go, repeat=1)


def _straight_port_rate(steps: int) -> float:
    """Path-steps/s of the MATLAB loop of B.2 written step by step in Python."""
    sde = thesis_sde()
    increments = BrownianMotion(0, 1).increments(steps, THESIS_DT)[0]

    def go() -> None:
        thesis_loop(
            sde.constants, "milstein", ZETA, MU0, THESIS_DT * steps, increments,
            sde.damping_frequencies,
        )  # fmt: skip

    return steps / best_time(go, repeat=1)


def _peer_rates(loop, say) -> list[BenchmarkResult]:
    versions = peers.available()
    if versions is None:
        return [
            BenchmarkResult(
                "peer library: torchsde not installed (pip install 'labgyro[peers]')", math.nan, ""
            )
        ]
    results = []
    with _one_core():
        for method in ("euler", "milstein"):
            say(f"torchsde {method}, {PATHS} paths")
            rate = peers.torchsde_rate(thesis_sde(), method, PATHS, 256, THESIS_DT)
            results.append(
                _against(f"{versions}: {method}, {PATHS} paths, one core", rate, loop, method)
            )
    return results


def _time_to_answer(say) -> list[BenchmarkResult]:
    """Steps and wall time to a growth-rate error below TOLERANCE, Milstein and exponential."""
    sde = thesis_sde(zeta=ANSWER_ZETA, mu0=ANSWER_MU0)
    finest = THESIS_STEPS * MILSTEIN_FACTORS[-1]

    def growth(scheme: str, steps: int, engine: str = "auto") -> np.ndarray:
        noise = BrownianMotion(3, ANSWER_PATHS, refinement=finest // steps)
        result = simulate(
            sde, scheme=scheme, duration=THESIS_DURATION, steps=steps, paths=ANSWER_PATHS,
            noise=noise, keep="summary", records=500, engine=engine,
        )  # fmt: skip
        return result.growth_rate()[0]

    say("the converged reference: exponential at 600000 and 300000 steps")
    reference = growth("exponential", REFERENCE_STEPS)
    check = float(np.mean(np.abs(growth("exponential", REFERENCE_STEPS // 2) - reference)))
    results = [
        BenchmarkResult(
            "reference check: exponential at 300000 vs 600000 steps, growth-rate difference",
            check,
            "1/s",
        )
    ]
    needed = {}
    for scheme, candidates in (
        ("exponential", EXPONENTIAL_STEPS),
        ("milstein", [THESIS_STEPS * f for f in MILSTEIN_FACTORS]),
    ):
        for steps in candidates:
            say(f"{scheme} at {steps} steps: growth-rate error")
            error = float(np.mean(np.abs(growth(scheme, steps) - reference)))
            results.append(
                BenchmarkResult(
                    f"{scheme} at {steps} steps: growth-rate error (zeta 0.03, mu0 65, "
                    f"{ANSWER_PATHS} paths)",
                    error,
                    "1/s",
                    TOLERANCE,
                    TOLERANCE / error,
                    against="the 10 1/s the answer allows",
                )
            )
            if error < TOLERANCE:
                needed[scheme] = steps
                break
    walls = {}
    with _one_core():
        for scheme, steps in needed.items():
            say(f"{scheme} at {steps} steps: wall time")

            def go(scheme=scheme, steps=steps) -> None:
                simulate(
                    sde, scheme=scheme, duration=THESIS_DURATION, steps=steps,
                    paths=ANSWER_PATHS, seed=3, keep="summary", records=500,
                )  # fmt: skip

            walls[scheme] = best_time(go, repeat=1)
    if set(walls) == {"milstein", "exponential"}:
        results += [
            BenchmarkResult(
                f"time to answer, milstein at {needed['milstein']} steps, one core",
                walls["milstein"],
                "s",
            ),
            BenchmarkResult(
                f"time to answer, exponential at {needed['exponential']} steps, one core",
                walls["exponential"],
                "s",
                walls["milstein"],
                walls["milstein"] / walls["exponential"],
                against="milstein's time to answer",
            ),
        ]
        versions = peers.available()
        if versions is not None:
            with _one_core():
                rate = peers.torchsde_rate(sde, "milstein", ANSWER_PATHS, 2000, THESIS_DT)
            wall = ANSWER_PATHS * needed["milstein"] / rate
            results.append(
                BenchmarkResult(
                    f"time to answer, {versions} milstein at {needed['milstein']} steps "
                    "(extrapolated from 2000 steps)",
                    wall,
                    "s",
                    walls["milstein"],
                    walls["milstein"] / wall,
                    against="labgyro milstein's time to answer",
                )
            )
    else:
        missing = sorted({"milstein", "exponential"} - set(walls))
        results.append(
            BenchmarkResult(f"no step tried reached 10 1/s for {', '.join(missing)}", math.nan, "")
        )
    return results


def _stability_map() -> list[BenchmarkResult]:
    constants = ring_constants(preset("mems"))
    walls = {}
    for engine in ("compiled", "numpy") if resolve("auto") == "compiled" else ("numpy",):
        problem = ThresholdProblem(constants, "thesis", "ito", engine=engine)
        start = time.perf_counter()
        threshold_map(problem, THESIS_ZETAS, executor="local")
        walls[engine] = time.perf_counter() - start
    label = "labgyro stability --criterion thesis, 14 damping ratios, two cores"
    if "compiled" not in walls:
        return [BenchmarkResult(f"{label}, numpy engine", walls["numpy"], "s")]
    return [
        BenchmarkResult(f"{label}, numpy engine", walls["numpy"], "s"),
        BenchmarkResult(
            f"{label}, compiled engine",
            walls["compiled"],
            "s",
            walls["numpy"],
            walls["numpy"] / walls["compiled"],
            against="the same map, numpy engine",
        ),
    ]


@contextlib.contextmanager
def _one_core() -> Iterator[None]:
    """Every thread of the process on one core (where the platform can), the kernels on one."""
    with threads(1), one_core():
        yield
