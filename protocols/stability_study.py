"""``stability-study``: the Chapter 4 numerical study as a protocol, in the run-file format.

For each damping ratio: the critical noise intensity mu0* by each chosen criterion
(:mod:`labgyro.stochastic.thresholds`; Figure 4.6), logged to the run's event log as it
is found, and sample paths of the ring SDE just below and above the exact mean-square
threshold, stored as the run's samples (channels ``q1`` and ``q2``, m) so that replay,
the GUI and ``labgyro analyze`` treat them like any recorded run. The analysis reads
the thresholds back from the file and measures each path's growth rate from its
samples. The rig is not used (it is left in its safe state, as after any protocol).
"""

import math
from typing import Any

import numpy as np

from drivers.interfaces import Block, Channel, InterlockError
from labgyro.errors import InputError
from labgyro.plots import Curve, Panel
from labgyro.ring import mismatch_mass_matrix, preset, ring_constants
from labgyro.stochastic import ConstantRate, Interpretation, RingSDE, Scheme
from labgyro.stochastic.simulate import simulate
from labgyro.stochastic.thresholds import (
    THESIS_DURATION,
    THESIS_STEPS,
    Criterion,
    ThresholdProblem,
    critical_intensity,
)
from labgyro.storage.reader import RunReader
from labgyro.storage.results import AnalysisResult, ResultArray
from protocols.base import Protocol, ProtocolResult
from protocols.parameters import Parameter
from protocols.segments import protocol_records, read_segments
from protocols.session import Session
from protocols.steps import Step

CRITERION_COLOURS = {
    "exact-ms": (0, 0, 0),
    "scheme-ms": (210, 30, 30),
    "lyapunov": (30, 140, 60),
    "thesis": (31, 90, 200),
}
PATH_CHANNELS = (Channel("q1", "m"), Channel("q2", "m"))


class PathSource:
    """A DAQ whose samples are computed SDE paths: steps queue them, reads return them.

    Time is virtual: a block is whatever the last computation queued, in order.
    """

    name = "ring SDE (computed)"

    def __init__(self, rate: float) -> None:
        self._rate = rate
        self._queued: list[np.ndarray] = []
        self._next = 0
        self._running = False

    @property
    def channels(self) -> tuple[Channel, ...]:
        return PATH_CHANNELS

    @property
    def rate(self) -> float:
        return self._rate

    def queue(self, samples: np.ndarray) -> None:
        """Queue (samples x 2) values of q1 and q2, m."""
        self._queued.append(np.asarray(samples, dtype=float))

    def start(self) -> None:
        self._running = True

    def read_block(self, timeout: float | None = None) -> Block:
        if not (self._running and self._queued):
            raise InterlockError(self.name, "read_block", "no computed samples queued", "")
        data = self._queued.pop(0)
        block = Block(self._next, self._rate, ("q1", "q2"), ("m", "m"), data)
        self._next = block.next_index
        return block

    def stop(self) -> None:
        self._running = False

    def safe_state(self) -> None:
        self.stop()

    def close(self) -> None:
        self.stop()


def _problem(values: dict[str, Any], criterion: str) -> ThresholdProblem:
    return ThresholdProblem(
        ring_constants(preset("mems")),
        Criterion(criterion),
        values["interpretation"],
        rate=values["rate"],
        mass_matrix=mismatch_mass_matrix(values["mismatch"]),
    )


class ComputeThresholds(Step):
    """mu0* at every damping ratio by one criterion, each logged as it is found."""

    rehearsed = False  # computation only: the dry run leaves it out

    def __init__(self, values: dict[str, Any], criterion: str) -> None:
        self.values, self.criterion = values, criterion

    @property
    def description(self) -> str:
        zetas = ", ".join(f"{z:g}" for z in self.values["zetas"])
        return f"compute mu0* by {self.criterion} at zeta = {zetas}"

    def perform(self, session: Session) -> None:
        problem = _problem(self.values, self.criterion)
        for zeta in self.values["zetas"]:
            session.check_abort()
            session.note(f"{self.criterion}: zeta {zeta:g}")
            threshold = critical_intensity(problem, zeta)
            record = {"criterion": self.criterion, "zeta": zeta, "mu0": threshold.mu0}
            session.log_record(threshold=record)


class SimulatePath(Step):
    """One SDE path at ``zeta`` and ``factor`` x the exact threshold, recorded as a segment."""

    rehearsed = False  # computation only: the dry run leaves it out

    def __init__(self, values: dict[str, Any], zeta: float, factor: float) -> None:
        self.values, self.zeta, self.factor = values, zeta, factor

    @property
    def description(self) -> str:
        return f"path at zeta {self.zeta:g}, {self.factor:g} x the exact threshold"

    def perform(self, session: Session) -> None:
        values = self.values
        constants = ring_constants(preset("mems"))
        exact = math.sqrt(self.zeta * constants.stationary_frequency) / constants.gamma
        mu0 = self.factor * exact
        sde = RingSDE(
            constants,
            values["interpretation"],
            self.zeta,
            mu0,
            profile=ConstantRate(values["rate"]),
            mass_matrix=mismatch_mass_matrix(values["mismatch"]),
        )
        session.note(self.description)
        result = simulate(
            sde,
            scheme=values["scheme"],
            duration=values["path_time"],
            steps=values["path_steps"],
            seed=values["seed"],
            records=values["records"],
            abort=lambda: session.control.aborted,
        )
        session.check_abort()
        samples = result.states[0, 0, :, 0::2]
        session.daq.queue(samples)  # the protocol's PathSource
        session.record(samples.shape[0] / session.rate, "path", zeta=self.zeta, mu0=mu0)


class StabilityStudy(Protocol):
    """Figure 4.6 and its sample paths, as a run file."""

    name = "stability-study"
    title = "Noise thresholds against damping ratio and sample paths (Figure 4.6)"
    description = (
        "Thesis Chapter 4: the critical intensity mu0* of the rate noise against the damping "
        "ratio by each criterion, with SDE paths just below and above the exact threshold"
    )
    parameters = (
        Parameter(
            "zetas",
            "dimensionless",
            (0.03, 0.08, 0.13),
            "damping ratios",
            "",
            1e-4,
            1.0,
            is_list=True,
        ),
        Parameter(
            "criteria",
            "choice",
            ("exact-ms",),
            "criteria of stability",
            choices=tuple(c.value for c in Criterion),
            is_list=True,
        ),
        Parameter(
            "interpretation",
            "choice",
            "ito",
            "reading of the noise",
            choices=tuple(i.value for i in Interpretation),
        ),
        Parameter("rate", "angular_rate", 2 * math.pi, "nominal rate", "rad/s", -1e3, 1e3),
        Parameter("mismatch", "dimensionless", 0.0, "mass mismatch dm", "", 0.0, 0.5),
        Parameter(
            "path_factors",
            "dimensionless",
            (0.5, 1.5),
            "paths at these multiples of the exact threshold",
            "",
            0.0,
            100.0,
            is_list=True,
        ),
        Parameter(
            "scheme",
            "choice",
            "exponential",
            "scheme of the paths",
            choices=tuple(s.value for s in Scheme),
        ),
        Parameter("path_time", "time", THESIS_DURATION, "duration of a path", "ms", 1e-6, 10.0),
        Parameter("path_steps", "integer", THESIS_STEPS, "steps of a path", "", 10, 10**8),
        Parameter("records", "integer", 3000, "samples stored per path", "", 10, 10**6),
        Parameter("seed", "integer", 0, "seed of the Brownian paths", "", 0, 2**31),
    )

    def data_source(self, values: dict[str, Any]) -> PathSource:
        return PathSource(self._sample_rate(values))

    def _sample_rate(self, values: dict[str, Any]) -> float:
        stride = max(values["path_steps"] // values["records"], 1)
        return values["path_steps"] / (values["path_time"] * stride)

    def plan(self, values: dict[str, Any]) -> list[Step]:
        if values["records"] > values["path_steps"]:
            raise InputError(
                f"records {values['records']} must not exceed path_steps {values['path_steps']}"
            )
        steps: list[Step] = [ComputeThresholds(values, c) for c in values["criteria"]]
        steps += [
            SimulatePath(values, zeta, factor)
            for zeta in values["zetas"]
            for factor in values["path_factors"]
        ]
        return steps

    def analyze(self, reader: RunReader, values: dict[str, Any]) -> ProtocolResult:
        thresholds = _logged_thresholds(reader)
        segments = read_segments(reader, "path")
        constants = ring_constants(preset("mems"))
        w0 = constants.stationary_frequency
        growth = []
        for segment in segments:
            q = segment.data(reader)
            times = np.arange(q.shape[0]) / reader.rate
            growth.append(_amplitude_growth_rate(times, q, w0))
        zetas = np.array(values["zetas"])
        arrays: dict[str, ResultArray] = {"zeta": ResultArray(zetas, "1")}
        summary: dict[str, Any] = {"zeta": zetas.tolist()}
        for criterion in values["criteria"]:
            mu0 = np.array([thresholds.get((criterion, z), math.nan) for z in zetas])
            arrays[f"mu0_{criterion.replace('-', '_')}"] = ResultArray(mu0, "rad/sqrt(s)")
            summary[f"mu0_{criterion.replace('-', '_')}"] = mu0.tolist()
        arrays["path_zeta"] = ResultArray(np.array([s.tags["zeta"] for s in segments]), "1")
        arrays["path_mu0"] = ResultArray(np.array([s.tags["mu0"] for s in segments]), "rad/sqrt(s)")
        arrays["path_growth_rate"] = ResultArray(np.array(growth), "1/s")
        summary["paths"] = [
            {"zeta": s.tags["zeta"], "mu0": s.tags["mu0"], "growth_rate_1_s": g}
            for s, g in zip(segments, growth, strict=True)
        ]
        first = f"mu0_{values['criteria'][0].replace('-', '_')}"
        result = AnalysisResult(arrays, signal=first, axes=("zeta",))
        lines = tuple(
            f"zeta {z:.3g}: "
            + ", ".join(f"{c} {thresholds.get((c, z), math.nan):.2f}" for c in values["criteria"])
            + " rad/sqrt(s)"
            for z in zetas
        )
        figures = {"thresholds": [_threshold_panel(zetas, thresholds, values)]}
        if segments:
            figures["paths"] = [_path_panel(reader, segments, w0)]
        return ProtocolResult(summary, result, figures, lines)


def _logged_thresholds(reader: RunReader) -> dict[tuple[str, float], float]:
    records = (record["threshold"] for record in protocol_records(reader, "threshold"))
    return {(record["criterion"], record["zeta"]): record["mu0"] for record in records}


def _log_amplitude(q: np.ndarray) -> np.ndarray:
    return 0.5 * np.log(np.maximum(np.sum(q * q, axis=1), np.finfo(float).tiny))


def _amplitude_growth_rate(times: np.ndarray, q: np.ndarray, w0: float) -> float:
    """Least-squares slope of log |q| over the path's second half, 1/s (oscillation averaged)."""
    half = times.size // 2
    period = 2.0 * math.pi / w0
    window = max(1, round(period / (times[1] - times[0]))) if times.size > 1 else 1
    smoothed = np.convolve(np.sum(q * q, axis=1), np.ones(window) / window, mode="valid")
    logs = 0.5 * np.log(np.maximum(smoothed, np.finfo(float).tiny))[half:]
    t = times[: smoothed.size][half:]
    if t.size < 2:
        return math.nan
    return float(np.polyfit(t, logs, 1)[0])


def _threshold_panel(zetas, thresholds, values) -> Panel:
    curves = [
        Curve(
            zetas,
            np.array([thresholds.get((c, z), math.nan) for z in zetas]),
            c,
            CRITERION_COLOURS.get(c, (0, 0, 0)),
            symbol="o",
        )
        for c in values["criteria"]
    ]
    return Panel(
        curves,
        "Critical noise intensity (Figure 4.6)",
        "damping ratio zeta",
        "",
        "mu0*",
        "rad/sqrt(s)",
        legend="top-left",  # the thresholds rise to the right
    )


def _path_panel(reader: RunReader, segments, w0: float) -> Panel:
    curves = []
    colours = (
        (31, 90, 200),
        (210, 30, 30),
        (30, 140, 60),
        (0, 0, 0),
        (150, 60, 170),
        (230, 140, 0),
    )
    for k, segment in enumerate(segments):
        q = segment.data(reader)
        times = np.arange(q.shape[0]) / reader.rate
        label = f"zeta {segment.tags['zeta']:g}, mu0 {segment.tags['mu0']:.1f}"
        curves.append(Curve(times, np.exp(_log_amplitude(q)), label, colours[k % len(colours)]))
    return Panel(
        curves,
        "Sample paths: |q| below and above the exact threshold",
        "time",
        "s",
        "|q|",
        "m",
        log_y=True,
        legend="top-left",
    )
