"""Experiment protocols: typed parameters, a plan of steps, a dry run, a safe run, an analysis.

A :class:`Protocol` declares its :class:`~protocols.parameters.Parameter` s, turns
their values into a plan (:meth:`Protocol.plan`, a list of
:class:`~protocols.steps.Step`), and analyses a stored run (:meth:`Protocol.analyze`).

:func:`dry_run` checks the whole plan (every set point against the rig's limits, the
channels it needs, the total duration), then rehearses it on a recording rig where every
command is checked (:mod:`protocols.rehearsal`), and raises :class:`PlanError` naming
the problems before anything moves. :func:`run_protocol` does the dry run, opens the run
file, performs the plan, and on *every* exit (done, aborted, failed, Ctrl-C) puts the
rig in its safe state, then closes the run file with the status that tells what
happened; a complete run is analysed, its results stored in the run file's ``/results``
and its figures written as PNG next to it, and what it measured for the next runs
(:meth:`Protocol.measured`) recorded in the data directory's rig state
(:mod:`labgyro.rig_state`). A parameter given as ``measured`` takes the newest recorded
value (:func:`~protocols.parameters.resolve_measured`), noted in the run's log.
"""

import abc
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, ClassVar

from drivers.interfaces import DAQ, InterlockError, SafeStateError
from labgyro.acquisition import AcquisitionStats
from labgyro.errors import InputError
from labgyro.operator import Prompt
from labgyro.plots import Panel
from labgyro.rig import Rig
from labgyro.rig_config import Limits, RigConfig
from labgyro.rig_state import Measured, RigState, state_path
from labgyro.storage.reader import RunReader
from labgyro.storage.results import AnalysisResult, store_result
from labgyro.storage.schema import RunMetadata, RunStatus
from labgyro.storage.writer import RunWriteError, RunWriter
from protocols.parameters import Parameter, measured_note, resolve, resolve_measured
from protocols.rehearsal import Rehearsal, RehearsalRefused
from protocols.rehearsal import rehearse as rehearse_steps
from protocols.session import WRITER_MEMORY_BUDGET, RunAborted, RunControl, Session, StepPaused
from protocols.steps import Step

#: Writes a figure's panels to a PNG file and returns its path.
FigureWriter = Callable[[Path, list[Panel]], Path]


@dataclass(frozen=True, eq=False)
class ProtocolResult:
    """What a protocol's analysis returns.

    Attributes:
        summary: the results as JSON-ready values with units in the keys
            (``natural_frequency_hz``); ``labgyro run --json`` prints them.
        arrays: the arrays stored in the run file's ``/results`` group.
        figures: PNG figures by name, each a list of panels.
        lines: the results as a few lines of text for the terminal.
    """

    summary: dict[str, Any]
    arrays: AnalysisResult | None = None
    figures: dict[str, list[Panel]] = field(default_factory=dict)
    lines: tuple[str, ...] = ()


class Protocol(abc.ABC):
    """An experiment: its parameters, its plan, its analysis (see module docstring)."""

    #: Name on the command line, e.g. ``"frequency-sweep"``.
    name: ClassVar[str]
    #: One line for listings.
    title: ClassVar[str]
    #: Where in the thesis it comes from and what it measures.
    description: ClassVar[str]
    #: Its parameters, in form order.
    parameters: ClassVar[tuple[Parameter, ...]] = ()

    @abc.abstractmethod
    def plan(self, values: dict[str, Any]) -> list[Step]:
        """The steps for parameter ``values`` (SI), computed from the values alone."""

    def required_channels(self, values: dict[str, Any]) -> tuple[str, ...]:
        """DAQ channels the protocol needs."""
        return ()

    def cleanup(self, values: dict[str, Any]) -> list[Prompt]:
        """What the operator must undo by hand when a run ends early (after the safe state).

        E.g. take a test mass off the ring. Asked after an abort or a failure, not after
        Ctrl-C (the terminal is the operator's then); a complete run's plan undoes it itself.
        """
        return []

    def data_source(self, values: dict[str, Any]) -> DAQ | None:
        """A source of samples of the protocol's own (a computation), or None: the rig's DAQ."""
        return None

    def analyze(self, reader: RunReader, values: dict[str, Any]) -> ProtocolResult | None:
        """The results of a stored run of this protocol; None for a protocol without analysis."""
        return None

    def measured(self, result: ProtocolResult) -> dict[str, Measured]:
        """What a complete run measured for later runs, by rig-state quantity name.

        Recorded in the rig state after the analysis (:func:`run_protocol`); a value the
        analysis could not find (nan) is left out. Nothing by default.
        """
        return {}

    def resolve(self, given: dict[str, Any]) -> dict[str, Any]:
        """Every parameter's value, SI: defaults updated with ``given`` (text or values)."""
        return resolve(self.parameters, given, self.name)


class PlanError(InputError):
    """The dry run refused the plan; ``problems`` lists every reason."""

    def __init__(self, protocol: str, problems: Sequence[str]) -> None:
        self.problems = tuple(problems)
        super().__init__(
            f"dry run of {protocol} refused the plan before anything moved: "
            + "; ".join(self.problems)
        )


@dataclass(frozen=True, eq=False)
class Plan:
    """A checked plan: the values, the steps, the rig time they take (s), and what its
    rehearsal on the recording rig sent (nothing when it was not rehearsed)."""

    protocol: Protocol
    values: dict[str, Any]
    steps: tuple[Step, ...]
    duration_s: float
    rehearsal: Rehearsal = field(default_factory=Rehearsal)


def dry_run(
    protocol: Protocol, config: RigConfig, given: dict[str, Any], *, rehearse: bool = True
) -> Plan:
    """Check the whole plan against the rig; PlanError (or InputError) before anything moves.

    First what the steps declare (their set points, the channels, the duration); then,
    with ``rehearse``, the plan performed on a recording rig, every command it sends
    checked against the limits (:mod:`protocols.rehearsal`): seconds of work for a long
    plan, so a form that checks as the operator types passes ``rehearse=False``.
    """
    values = protocol.resolve(given)
    steps = tuple(protocol.plan(values))
    limits: Limits = config.limits
    problems = [
        f"step {number} ({step.description}): {problem}"
        for number, step in enumerate(steps, start=1)
        for problem in step.problems(limits)
    ]
    channels = [channel.name for channel in config.daq.channels]
    problems += [
        f"the rig has no DAQ channel {name!r} (it has {', '.join(channels)})"
        for name in protocol.required_channels(values)
        if name not in channels
    ]
    duration = sum(step.duration(limits) for step in steps)
    if duration > limits.max_run_time:
        problems.append(
            f"the plan takes {duration / 3600.0:.3g} h of rig time, beyond the rig's limit "
            f"{limits.max_run_time / 3600.0:.3g} h (limits.max_run_time)"
        )
    if problems:
        raise PlanError(protocol.name, problems)
    rehearsal = Rehearsal()
    if rehearse:
        try:
            rehearsal = rehearse_steps(steps, config, duration)
        except RehearsalRefused as refused:
            raise PlanError(protocol.name, [refused.problem]) from None
    return Plan(protocol, values, steps, duration, rehearsal)


@dataclass(frozen=True, eq=False)
class RunOutcome:
    """How a run ended.

    Attributes:
        protocol: its name.
        status: complete, aborted or failed (as recorded in the run file).
        run_file: the run file (None for a protocol that records nothing).
        reason: why it did not complete, or what a complete run warns of (inputs that
            clipped); "" when there is nothing to say.
        result: the analysis of a complete run, or None.
        figures: PNG files written.
        error: the exception that ended it (or that the analysis raised), or None.
        acquisition: what the acquisition saw (samples, rate, gaps, overflows), or None.
    """

    protocol: str
    status: RunStatus
    run_file: Path | None
    reason: str = ""
    result: ProtocolResult | None = None
    figures: tuple[Path, ...] = ()
    error: BaseException | None = None
    acquisition: AcquisitionStats | None = None


def _json_values(values: dict[str, Any]) -> dict[str, Any]:
    return {
        key: list(value) if isinstance(value, tuple) else value for key, value in values.items()
    }


def run_protocol(
    protocol: Protocol,
    rig: Rig,
    given: dict[str, Any] | None = None,
    *,
    directory: Path | None = None,
    control: RunControl | None = None,
    operator_notes: str = "",
    save_figure: FigureWriter | None = None,
) -> RunOutcome:
    """Dry-run, then run ``protocol`` on ``rig`` with parameters ``given`` (see module doc).

    ``save_figure(path, panels)`` writes a figure (the GUI layer's); None writes none.
    A parameter given as the text ``measured`` is the newest value of its quantity in the
    rig state of ``directory`` (InputError, before anything moves, when there is none).
    Raises PlanError/InputError from the dry run (nothing has moved, no file is made),
    InterlockError while STOP is latched (nothing sent, no file made), SafeStateError
    when the rig could not be made safe (the run file is closed first), and
    KeyboardInterrupt after a Ctrl-C has been handled like an abort.
    """
    directory = Path(directory if directory is not None else rig.config.data_directory)
    state = RigState(state_path(directory))
    given, used = resolve_measured(protocol.parameters, given or {}, state)
    plan = dry_run(protocol, rig.config, given)
    refusal = latched_refusal(rig, protocol)
    if refusal is not None:
        raise refusal
    control = control or RunControl()
    seeds = {"simulation": rig.config.simulation.seed} if rig.config.simulated else {}
    metadata = RunMetadata(
        protocol=protocol.name,
        backend=rig.backend,
        protocol_parameters=_json_values(plan.values),
        rig_config=rig.config.document,
        seeds=seeds,
        operator_notes=operator_notes,
    )
    directory.mkdir(parents=True, exist_ok=True)
    source = protocol.data_source(plan.values)
    daq = source if source is not None else rig.daq
    writer = RunWriter.create(
        directory,
        metadata,
        daq.channels,
        daq.rate,
        prefix=protocol.name,
        memory_budget=WRITER_MEMORY_BUDGET,
    )
    if control is not None and control.on_run_file is not None:
        control.on_run_file(writer.path)
    session = Session(rig, writer, control, plan.duration_s, daq=source)
    status, reason, error, interrupted = RunStatus.COMPLETE, "", None, False
    rig.log_to(session.log_event)
    rig.wait_with(session.wait_at_prompt)
    by_name = {parameter.name: parameter for parameter in protocol.parameters}
    for name, entry in used.items():
        session.note(measured_note(by_name[name], entry))
    try:
        session.start()
        with rig.acting_as(f"run {protocol.name}"):
            _perform(plan.steps, session)
    except RunAborted as aborted:
        status, reason = RunStatus.ABORTED, str(aborted)
    except KeyboardInterrupt:
        status, reason, interrupted = RunStatus.ABORTED, "interrupted (Ctrl-C)", True
    except Exception as failure:
        if rig.stop_latched and isinstance(failure, InterlockError):
            status, reason = RunStatus.ABORTED, control.reason or rig.inhibit.reason
        else:
            status, reason = RunStatus.FAILED, f"{type(failure).__name__}: {failure}"
            error = failure
    rig.wait_with(None)
    try:
        session.stop()
    except Exception as failure:  # the safe state comes all the same
        status, error = RunStatus.FAILED, error or failure
        reason = _joined(reason, f"stopping the acquisition failed: {failure}")
    reason = _joined(reason, session.input_range.summary())
    with rig.acting_as(f"end of run {protocol.name}"):
        unsafe = _make_safe(rig)
    if unsafe is not None:
        status = RunStatus.FAILED
        reason = _joined(reason, str(unsafe))
    if status is not RunStatus.COMPLETE and not interrupted:
        reason = _clean_up(protocol, rig, plan.values, reason)
    rig.log_to(None)
    try:
        writer.close(status, reason)
    except RunWriteError as failure:
        status, reason, error = RunStatus.FAILED, str(failure), error or failure
    outcome = RunOutcome(
        protocol.name,
        status,
        writer.path,
        reason,
        error=error,
        acquisition=session.acquisition.stats,
    )
    if unsafe is not None:
        unsafe.add_note(f"the run file {writer.path} holds the data so far")
        raise unsafe
    if interrupted:
        raise KeyboardInterrupt(f"{protocol.name} interrupted; data kept in {writer.path}")
    if status is RunStatus.COMPLETE:
        outcome = analyze_outcome(protocol, outcome, plan.values, save_figure)
        outcome = record_measured(protocol, outcome, state)
    return outcome


def record_measured(protocol: Protocol, outcome: RunOutcome, state: RigState) -> RunOutcome:
    """Record what a complete, analysed run measured in ``state``; the outcome, with a
    failure to record added to its reason (the run itself stays complete)."""
    if outcome.result is None or outcome.run_file is None:
        return outcome
    try:
        state.record_all(protocol.measured(outcome.result), outcome.run_file, protocol.name)
    except (InputError, OSError) as failure:
        reason = _joined(outcome.reason, f"its measured values were not recorded: {failure}")
        return replace(outcome, reason=reason)
    return outcome


def latched_refusal(rig: Rig, protocol: Protocol) -> InterlockError | None:
    """Why a run of ``protocol`` is refused now (STOP is latched), or None."""
    if not rig.stop_latched:
        return None
    return InterlockError(
        "rig",
        f"run {protocol.name}",
        f"refused: STOP is latched ({rig.inhibit.reason}); nothing moved, no file was made",
        "make the rig safe to move, then press Release STOP",
    )


def _perform(steps: Sequence[Step], session: Session) -> None:
    """Each step in turn; a pause holds at a step boundary, or interrupts a waiting step,
    which is then performed again from its start."""
    number = 0
    while number < len(steps):
        session.check_abort()
        session.hold_while_paused()
        session.begin_step()
        step = steps[number]
        try:
            with session.rig.commands_refused(None if step.rehearsed else step.description):
                step.perform(session)
        except StepPaused:
            continue
        number += 1


def _joined(*reasons: str) -> str:
    """The non-empty ``reasons``, joined by "; "."""
    return "; ".join(reason for reason in reasons if reason)


def _clean_up(protocol: Protocol, rig: Rig, values: dict[str, Any], reason: str) -> str:
    """Ask the protocol's clean-up prompts; the reason, with any left undone added."""
    for prompt in protocol.cleanup(values):
        try:
            done = rig.ask(prompt)
        except Exception as error:  # the run is already over: report, do not raise
            done, prompt = False, replace(prompt, title=f"{prompt.title} ({error})")
        if not done:
            reason += f"; NOT DONE: {prompt.title}: {prompt.instruction}"
    return reason


def _make_safe(rig: Rig) -> SafeStateError | None:
    """The rig's safe state; the failure to reach it, or None. The DAQ stops last."""
    try:
        rig.safe_state()
    except SafeStateError as failure:
        return failure
    except Exception as failure:  # not an instrument error: still report it as unsafe
        return SafeStateError("rig", "safe_state", str(failure), "check every instrument by hand")
    return None


def analyze_outcome(
    protocol: Protocol,
    outcome: RunOutcome,
    values: dict[str, Any],
    save_figure: "FigureWriter | None" = None,
) -> RunOutcome:
    """Analyse a complete run, store its results and write its figures."""
    try:
        with RunReader(outcome.run_file) as reader:
            result = protocol.analyze(reader, values)
        if result is None:
            return outcome
        if result.arrays is not None:
            store_result(outcome.run_file, protocol.name, result.arrays, _json_values(values))
        figures = tuple(
            save_figure(outcome.run_file.with_name(f"{outcome.run_file.stem}-{name}.png"), panels)
            for name, panels in result.figures.items()
            if save_figure is not None
        )
    except (InputError, ValueError, ArithmeticError) as failure:
        reason = _joined(outcome.reason, f"the run is complete but its analysis failed: {failure}")
        return replace(outcome, reason=reason, error=failure)
    return replace(outcome, result=result, figures=figures)
