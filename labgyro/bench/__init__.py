"""Benchmarks behind ``labgyro bench TARGET``: measured figures next to a baseline, as ratios.

Every target returns a list of :class:`BenchmarkResult`; ``labgyro bench TARGET --json``
prints ``{"benchmarks": [{"name", "value", "unit", "baseline", "ratio"}, ...]}``. Timings
are measured here, never asserted in tests (see manuals/performance.md).
"""

import contextlib
import os
import time
from collections.abc import Callable, Iterator
from dataclasses import asdict, dataclass


@dataclass(frozen=True)
class BenchmarkResult:
    """One measured figure.

    Attributes:
        name: what was measured.
        value: the figure, in ``unit``.
        unit: e.g. "path-steps/s" or "s".
        baseline: the same figure for the reference it is compared with (None if none).
        ratio: how many times better than the baseline: value / baseline for rates,
            baseline / value for durations and errors.
        against: what the baseline is (None: no baseline, or a target named in ``name``).
    """

    name: str
    value: float
    unit: str
    baseline: float | None = None
    ratio: float | None = None
    against: str | None = None

    def as_dict(self) -> dict:
        """The JSON form."""
        return asdict(self)


def best_time(function: Callable[[], object], *, repeat: int = 3) -> float:
    """Shortest wall time of ``repeat`` calls of ``function``, s."""
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        function()
        times.append(time.perf_counter() - start)
    return min(times)


@contextlib.contextmanager
def one_core() -> Iterator[None]:
    """Pin every thread of this process to one core (where the platform can), then restore.

    Pinning the calling thread alone leaves the threads started before it (OpenBLAS's pool
    among them) free to spin on the measured core: that halved the world's figures in about
    one process in three here.
    """
    pin = getattr(os, "sched_setaffinity", None)
    if pin is None:
        yield
        return
    core = {min(os.sched_getaffinity(0))}
    saved = {}
    for thread in _thread_ids():
        with contextlib.suppress(OSError):  # the thread ended meanwhile
            saved[thread] = os.sched_getaffinity(thread)
            pin(thread, core)
    try:
        yield
    finally:
        for thread, cores in saved.items():
            with contextlib.suppress(OSError):
                pin(thread, cores)


def _thread_ids() -> list[int]:
    """This process's thread ids (Linux), or [0]: the calling thread."""
    try:
        return [int(name) for name in os.listdir("/proc/self/task")]
    except OSError:
        return [0]
