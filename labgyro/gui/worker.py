"""The rig worker: the one thread that commands the instruments while the GUI runs (no Qt).

The GUI thread never calls an instrument: it queues manual commands (:meth:`RigWorker.
call`) and runs (:meth:`RigWorker.run`), and the worker reports back with the dataclasses
of :mod:`labgyro.gui.messages`. Between runs it polls the table and the shaker and keeps
a live view: an :class:`~labgyro.acquisition.Acquisition` of ``rig.daq`` with the worker
as its subscriber, paced as the rig says (a replay is asked for samples at the wall
clock's pace). It is the rig's :attr:`~labgyro.rig.Rig.acquisition` while it runs, so
STOP's safe state leaves the DAQ to its reader. A run stops it first; the run's
:class:`~protocols.session.RunControl` then hands its blocks, progress, notes and run file
to the worker, and manual commands are refused until it ends.

STOP does not go through the worker (:mod:`labgyro.gui.stop`): it latches the rig, aborts
the run and drops the queued commands (:meth:`RigWorker.abort`), then commands the safe
state from its own thread. While STOP is latched the rig refuses every energising command
before a byte is sent; the worker reports that refusal, and refuses a run at once.

:meth:`RigWorker.add_note` queues an operator note; the run's block callback logs it as an
``operator`` event ``{"note": text, "utc": time}``, so none is written outside a run file
and none is lost without a report. The instruments' states, and the account of the
generator, are kept by :class:`~labgyro.gui.instrument_health.InstrumentHealth`.
"""

import contextlib
import datetime
import json
import math
import queue
import threading
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from drivers.interfaces import (
    Block,
    InstrumentError,
    InterlockError,
    SafeStateError,
    ShakerState,
    TableStatus,
)
from drivers.transport import LinkEvent
from labgyro.acquisition import Acquisition
from labgyro.errors import InputError
from labgyro.gui.instrument_health import DAQ, SWITCHED_OFF, InstrumentHealth
from labgyro.gui.loop_updates import forward as forward_loop_update
from labgyro.gui.messages import (
    CommandDone,
    CommandFailed,
    CommandRefused,
    InstrumentState,
    ManualCommand,
    NoteLost,
    NoteStored,
    RigState,
    RunFileCreated,
    RunFinished,
    RunNote,
    RunProgress,
    RunRefused,
    RunStarted,
    ScopeBlock,
    Unsafe,
    WorkerEnded,
    WorkerError,
)
from labgyro.rig import Rig
from labgyro.storage.replay import EndOfReplay
from labgyro.storage.schema import RunStatus
from protocols.base import Protocol, RunOutcome, latched_refusal, run_protocol
from protocols.session import RunAborted, RunControl

#: Longest the worker waits for a command before it looks at the live view again, s.
TICK_S = 0.05
#: Pause after a failed start or read of the live view before the next attempt, s.
RETRY_S = 1.0
#: Least wall time between two progress reports, s.
PROGRESS_INTERVAL_S = 0.05


@dataclass(frozen=True)
class _Call:
    command: ManualCommand
    generation: int

    @property
    def what(self) -> str:
        return self.command.description


@dataclass(frozen=True)
class _Run:
    protocol: Protocol
    given: dict[str, Any]
    notes: str
    generation: int

    @property
    def what(self) -> str:
        return self.protocol.name


#: Queued by :meth:`RigWorker.quit`: the thread ends.
_QUIT = object()


class RigWorker:
    """The thread that owns ``rig`` (see module docstring); :meth:`start`, then :meth:`quit`.

    Args:
        rig: the rig.
        reports: where reports go (the GUI drains it).
        directory: folder of the run files.
        operator: the rig's GuiOperator (bound to each run, for aborts at a prompt).
        status_interval: seconds between two polls of the table and shaker when idle.
    """

    def __init__(
        self,
        rig: Rig,
        reports: queue.SimpleQueue,
        *,
        directory: Path,
        operator: Any = None,
        status_interval: float = 0.25,
    ) -> None:
        self.rig = rig
        self.reports = reports
        self.directory = Path(directory)
        self.operator = operator
        self.status_interval = status_interval
        self._commands: queue.SimpleQueue = queue.SimpleQueue()
        self._lock = threading.Lock()
        self._generation = 0  # counts STOPs: a command queued before a STOP is dropped
        self._control: RunControl | None = None
        self._busy = ""
        self._live: Acquisition | None = None
        self._live_since = 0.0
        self._last_progress = 0.0
        self._run_file: Path | None = None
        self._last_error = ""
        self._safe_states = 0
        self._notes: queue.SimpleQueue = queue.SimpleQueue()
        self._notes_lock = threading.Lock()  # a note is queued for a run, or refused
        self.health = InstrumentHealth(rig)
        rig.link_listeners.append(self._on_link)
        self._thread = threading.Thread(target=self._main, name="labgyro rig worker", daemon=True)

    # -- any thread's side -----------------------------------------------------------------

    def start(self) -> None:
        """Start the thread (it starts the live view)."""
        self._thread.start()

    @property
    def busy(self) -> str:
        """The protocol running now, or ""."""
        return self._busy

    @property
    def instruments(self) -> tuple[InstrumentState, ...]:
        """Every instrument's state as last seen, in the safe state's order."""
        return self.health.instruments

    @property
    def alive(self) -> bool:
        """Whether the thread runs."""
        return self._thread.is_alive()

    @property
    def generator_state(self) -> str:
        """The generator as last commanded (``sine 10.4 Hz, 1 Vpp, offset 0 V``), or at its
        minimum after a safe state (``at minimum 10 mVpp, modulation off``)."""
        return self.health.generator

    @property
    def safe_states(self) -> int:
        """How many safe states the worker has been told of (:meth:`note_safe_state`)."""
        return self._safe_states

    def note_safe_state(self, error: BaseException | None) -> None:
        """The rig's safe state was commanded (any thread): reached (``error`` None), or not."""
        self.health.safe_state(error)
        self._safe_states += 1

    def add_note(self, text: str) -> bool:
        """Queue an operator note for the event log of the run in progress; False when no
        run is in progress. The outcome is reported (NoteStored or NoteLost)."""
        utc = datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds")
        with self._notes_lock:
            if not self._busy:
                return False
            self._notes.put((text, utc.replace("+00:00", "Z")))
        return True

    @property
    def paused(self) -> bool:
        """Whether the run in progress is paused (asked to hold)."""
        control = self._control
        return control is not None and control.paused

    def call(self, command: ManualCommand) -> bool:
        """Queue a manual command; False (and a report) if refused now (a protocol runs).

        While STOP is latched the command is queued all the same: the rig refuses what
        would move or energise something (reported as refused, with the rig's text),
        and lets the rest (STO, servo off, minimum output, readings) through.
        """
        if self._busy:
            self._refuse_busy(command.description)
            return False
        self._commands.put(_Call(command, self._generation))
        return True

    def run_refusal(self, protocol: Protocol) -> InterlockError | None:
        """Why a run of ``protocol`` is refused now (STOP is latched), or None: the same
        refusal as :func:`protocols.base.run_protocol`'s (nothing moves, no file)."""
        return latched_refusal(self.rig, protocol)

    def run(self, protocol: Protocol, given: dict[str, Any], notes: str = "") -> bool:
        """Queue a run of ``protocol``; False (and a report) if one is running already or
        STOP is latched."""
        if self._busy:
            self._refuse_busy(protocol.name)
            return False
        refusal = self.run_refusal(protocol)
        if refusal is not None:
            self.reports.put(CommandRefused(str(refusal)))
            return False
        self._busy = protocol.name  # at once, so that a second Run is refused
        self._commands.put(_Run(protocol, dict(given), notes, self._generation))
        return True

    def pause(self) -> bool:
        """Hold the run in progress (see :meth:`RunControl.pause`); False if none runs."""
        with self._lock:
            control = self._control
        if control is None or control.aborted:
            return False
        control.pause()
        return True

    def resume(self) -> bool:
        """Resume the held run; False if none runs."""
        with self._lock:
            control = self._control
        if control is None:
            return False
        control.resume()
        return True

    def abort(self, reason: str) -> None:
        """Abort the run (if any) and drop every command queued so far."""
        with self._lock:
            self._generation += 1
            control = self._control
        if control is not None:
            control.abort(reason)
        if self.operator is not None:
            self.operator.withdraw()

    def quit(self, timeout: float = 30.0) -> bool:
        """Abort, stop the thread and wait up to ``timeout`` s; whether it ended."""
        self.abort("the window was closed")
        self._commands.put(_QUIT)
        if self._thread.is_alive():
            self._thread.join(timeout)
        return not self._thread.is_alive()

    # -- the worker thread ---------------------------------------------------------------

    def _main(self) -> None:
        last_status = -math.inf
        wait = 0.0
        error = self.health.identify_generator()
        if error is not None:
            self._report_error_once(f"the generator does not answer: {error}")
        try:
            while self._handle_commands(wait):
                live = self._keep_live_view()
                wait = TICK_S if live else RETRY_S
                now = time.monotonic()
                if live and now - last_status >= self.status_interval:
                    last_status = now
                    self._poll_status()
        except Exception as error:  # never silently: the GUI shows it
            self.reports.put(
                WorkerError(f"the rig worker stopped: {type(error).__name__}: {error}")
            )
        finally:
            self._stop_live()
            self.reports.put(WorkerEnded())

    def _handle_commands(self, wait: float) -> bool:
        """Do every queued command, waiting up to ``wait`` s for the first; False on quit."""
        while True:
            try:
                command = self._commands.get(timeout=wait)
            except queue.Empty:
                return True
            wait = 0.0
            if command is _QUIT:
                return False
            if command.generation != self._generation:
                self.reports.put(CommandRefused(f"{command.what}: cancelled by STOP"))
            elif isinstance(command, _Call):
                self._do_call(command.command)
            else:
                self._do_run(command)
            with self._notes_lock:  # a note the run did not take is said to be lost
                self._busy = ""
                self._store_notes(lost=True)

    def _do_call(self, command: ManualCommand) -> None:
        try:
            result = command.function(self.rig)
        except (InstrumentError, InputError, RunAborted) as error:
            if isinstance(error, InterlockError) and self.rig.stop_latched:
                self.reports.put(CommandRefused(f"{command.description}: {error}"))
                return  # the latch refused it: nothing was sent
            if isinstance(error, InstrumentError):
                self.health.command_failed(command, error)
            self.reports.put(CommandFailed(f"{command.description}: {error}"))
            return
        self.health.command_done(command)
        text = command.description if result is None else f"{command.description}: {result}"
        self.reports.put(CommandDone(text))

    def _do_run(self, command: _Run) -> None:
        protocol = command.protocol
        refusal = self.run_refusal(protocol)
        if refusal is not None:  # STOP latched after the Run was queued
            self.reports.put(RunRefused(protocol.name, str(refusal)))
            return
        self._stop_live()
        control = RunControl(
            on_progress=self._on_progress,
            on_block=self._on_run_block,
            on_note=lambda text: self.reports.put(RunNote(text)),
            on_run_file=self._on_run_file,
            on_record=lambda record: forward_loop_update(record, self.reports.put),
        )
        with self._lock:
            if command.generation != self._generation:  # a STOP came meanwhile
                self.reports.put(CommandRefused(f"{protocol.name}: cancelled by STOP"))
                return
            self._control = control
        if self.operator is not None:
            self.operator.bind(control)
        self._run_file = None
        self._last_progress = 0.0
        self.reports.put(RunStarted(protocol.name))
        self.health.mark(DAQ, "ok", f"recording ({protocol.name})")
        self._report_state(None, None, self._safe_states)
        try:
            outcome = run_protocol(
                protocol,
                self.rig,
                command.given,
                directory=self.directory,
                control=control,
                operator_notes=command.notes,
            )
        except SafeStateError as error:
            self.note_safe_state(error)
            self.reports.put(Unsafe(str(error)))
            self.reports.put(self._failed(protocol, error))
        except (InputError, InterlockError) as error:  # the dry run or the latch: no file
            self.reports.put(RunRefused(protocol.name, str(error)))
        except Exception as error:
            self.reports.put(WorkerError(f"{protocol.name}: {type(error).__name__}: {error}"))
            self.reports.put(self._failed(protocol, error))
        else:
            self.note_safe_state(None)  # every run ends with the rig's safe state
            self.reports.put(RunFinished(outcome))
        finally:
            with self._lock:
                self._control = None
            if self.operator is not None:
                self.operator.bind(None)

    def _failed(self, protocol: Protocol, error: BaseException) -> RunFinished:
        """A run that raised: failed, with the run file it made (or None)."""
        return RunFinished(
            RunOutcome(protocol.name, RunStatus.FAILED, self._run_file, str(error), error=error)
        )

    def _refuse_busy(self, what: str) -> None:
        self.reports.put(CommandRefused(f"{what}: refused, {self._busy} is running"))

    # -- callbacks of the run -------------------------------------------------------------

    def _on_run_file(self, path: Path) -> None:
        self._run_file = path
        self.reports.put(RunFileCreated(path))

    def _on_run_block(self, block: Block) -> None:
        """Each block of the run (its acquisition's thread): the scope, then what is queued."""
        self.reports.put(ScopeBlock(block, True))
        self._refuse_queued()
        self._store_notes()

    def _store_notes(self, *, lost: bool = False) -> None:
        """Log the queued notes to the run's event log (the run's block callback), or,
        after the run (``lost``), report them as not stored."""
        while True:
            try:
                text, utc = self._notes.get_nowait()
            except queue.Empty:
                return
            if lost:
                self.reports.put(NoteLost(text, utc))
                continue
            try:
                self.rig.log("operator", json.dumps({"note": text, "utc": utc}), reply="noted")
            except Exception as error:  # never on the acquisition's feet; said, not lost
                self.reports.put(NoteLost(f"{text} ({type(error).__name__}: {error})", utc))
            else:
                self.reports.put(NoteStored(text, utc))

    def _on_progress(self, fraction: float, text: str) -> None:
        now = time.monotonic()
        if now - self._last_progress >= PROGRESS_INTERVAL_S or fraction >= 1.0:
            self._last_progress = now
            self.reports.put(RunProgress(fraction, text))

    def _refuse_queued(self) -> None:
        """Refuse what was queued during the run (the protocol owns the instruments)."""
        while True:
            try:
                command = self._commands.get_nowait()
            except queue.Empty:
                return
            if command is _QUIT:
                self._commands.put(command)  # handled once the run has ended
                return
            self._refuse_busy(command.what)

    # -- the live view -------------------------------------------------------------------

    def _keep_live_view(self) -> bool:
        """Start, pace or restart the live view; False when the DAQ failed (retry later)."""
        if DAQ in self.health.powered_off():
            self._stop_live()
            self.health.mark(DAQ, "off", SWITCHED_OFF)
            return True
        live = self._live
        if live is None:
            try:
                live = self._start_live()
            except (InstrumentError, InputError) as error:
                return self._live_failed(error)
        failure = live.failure
        if failure is None:
            live.demand(round((time.monotonic() - self._live_since) * live.rate))
            if live.next_index > 0:
                self.health.mark(DAQ, "ok", "live view (not recorded)")
                self._last_error = ""
            return True
        self._stop_live()
        if isinstance(failure, EndOfReplay):
            self.reports.put(RunNote("live view: the replayed DAQ starts again from its start"))
            return True
        if isinstance(failure, (InstrumentError, InputError)):
            return self._live_failed(failure)
        raise failure

    def _start_live(self) -> Acquisition:
        demand, release = self.rig.pacing()
        live = Acquisition(self.rig.daq, demand=demand, release=release)
        live.subscribe(lambda block: self.reports.put(ScopeBlock(block, False)))
        self.rig.acquisition = live  # STOP's safe state leaves the DAQ to its reader
        try:
            live.start()
        except BaseException:
            self.rig.acquisition = None
            raise
        self._live, self._live_since = live, time.monotonic()
        return live

    def _stop_live(self) -> None:
        live, self._live = self._live, None
        if live is None:
            return
        try:
            with contextlib.suppress(InstrumentError):
                live.stop()
        finally:
            if self.rig.acquisition is live:
                self.rig.acquisition = None

    def _live_failed(self, error: InstrumentError | InputError) -> bool:
        self.health.mark(DAQ, "error", str(getattr(error, "problem", error)))
        self._report_error_once(f"live view: the DAQ failed: {error}")
        self._poll_status()
        return False

    # -- the instruments' state ----------------------------------------------------------

    def _on_link(self, event: LinkEvent) -> None:
        """A serial link was lost or came back (the link's thread): the log says so."""
        report = self.health.on_link(event)
        if report is not None:
            self.reports.put(report)

    def _report_error_once(self, text: str) -> None:
        if text != self._last_error:
            self._last_error = text
            self.reports.put(WorkerError(text))

    def _poll_status(self) -> None:
        """Query the table and the shaker (those not switched off) and report the rig's state."""
        safe_states = self._safe_states  # before the queries: what they come after
        table, shaker = self.health.poll()
        self._report_state(table, shaker, safe_states)

    def _report_state(
        self, table: TableStatus | None, shaker: ShakerState | None, safe_states: int
    ) -> None:
        self.reports.put(
            RigState(
                self.instruments,
                table,
                shaker,
                self.health.generator,
                self._live is not None or bool(self._busy),
                self._busy,
                safe_states,
            )
        )
