"""``labgyro bench world``: the simulated rig's real-time factor, three probes at 1 kHz, one core.

World seconds simulated per wall second (target 100, ideally 1000) for the default ring
(h = 0.5 ms) with a third probe, a 10.4 Hz drive and the table jogging at 2 rad/s: in
long advances and through the simulated DAQ in 100-sample blocks, each with the shaker
off and with its white noise on (every step has its own matrices then). Every thread of
the process is held to one core (``os.sched_setaffinity``, where the system has it) while
measuring, after the world's compiled kernels are in use (numba compiles them in the
background at first), in ROUNDS rounds that take the cases in turn, the best of each
counting.
"""

import importlib.util
import math
import time
from collections.abc import Callable

from labgyro.bench import BenchmarkResult, best_time, one_core
from labgyro.stochastic import forced
from sim_backends.config import ProbeSettings, RigSettings
from sim_backends.daq_sim import SimulatedDAQ
from sim_backends.world import World

TARGET = 100.0  # world s per wall s
DURATION = 20.0  # world s per measurement
BLOCK = 100  # samples per DAQ block
#: Rounds that take the cases in turn; the best of each counts (the machine's speed drifts).
ROUNDS = 5
#: Wait after building a world, s: OpenBLAS's idle threads spin about 0.1 s after the BLAS
#: calls of its construction (scipy's expm), on the measured core once it is pinned.
BLAS_SPIN = 0.3


def three_probe_world(*, shaking: bool) -> World:
    """The default rig with a third probe at 22.5 deg, driven at 10.4 Hz, jogging at 2 rad/s."""
    probes = (
        ProbeSettings("antinode", 0.0),
        ProbeSettings("node", math.pi / 4),
        ProbeSettings("between", math.pi / 8),
    )
    world = World(RigSettings(probes=probes))
    world.generator.sine(10.4, 1.0)
    world.table.servo_on()
    world.table.jog(2.0)
    if shaking:
        world.shaker.white_noise(0.5)
    world.advance(1.0)  # past the jog's ramp
    return world


def run(progress: Callable[[str], None] | None = None) -> list[BenchmarkResult]:
    """Real-time factors of the three cases against the target of 100."""
    say = progress or (lambda name: None)
    cases = {
        "long advances": (False, lambda world: world.advance(DURATION)),
        "long advances, shaker noise on": (True, lambda world: world.advance(DURATION)),
        "DAQ blocks of 100 samples": (False, _read_blocks),
        "DAQ blocks of 100 samples, shaker noise on": (True, _read_blocks),
    }
    _warm_up(say)
    fastest = dict.fromkeys(cases, math.inf)
    with one_core():
        for round_ in range(1, ROUNDS + 1):
            for label, (shaking, work) in cases.items():
                say(f"round {round_} of {ROUNDS}: {label}")
                world = three_probe_world(shaking=shaking)
                time.sleep(BLAS_SPIN)
                seconds = best_time(lambda world=world, work=work: work(world), repeat=2)
                fastest[label] = min(fastest[label], seconds)
    results = []
    for label, seconds in fastest.items():
        factor = DURATION / seconds
        name = f"world real-time factor, 3 probes at 1 kHz, {label}"
        results.append(
            BenchmarkResult(
                name, factor, "x real time", TARGET, factor / TARGET, against="the 100x target"
            )
        )
    return results


def _warm_up(say: Callable[[str], None], timeout: float = 300.0) -> None:
    """Step a shaken world until the world's compiled kernels are in use (none without numba)."""
    if importlib.util.find_spec("numba") is None:
        return
    say("compiling the world's kernels (numba; cached after the first time)")
    world, deadline = three_probe_world(shaking=True), time.monotonic() + timeout
    kernels = ("propagate_sampled", "held_input_midpoints")
    while not forced.kernels_ready(*kernels) and time.monotonic() < deadline:
        _read_blocks(world)


def _read_blocks(world: World) -> None:
    daq = SimulatedDAQ(world, samples_per_block=BLOCK)
    daq.start()
    for _ in range(round(DURATION * daq.rate / BLOCK)):
        daq.read_block()
    daq.stop()
