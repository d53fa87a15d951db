"""A protocol's view of one run: wait on the acquisition, mark segments, ask, pause, abort.

The DAQ runs from the start of the run to its end and every sample goes to the run
file. The acquisition pump (:class:`labgyro.acquisition.Acquisition`) owns the DAQ: it
reads every block and hands it to the writer, the input-range watch and the live view,
whatever the protocol does meanwhile. A protocol waits for sample indices
(:meth:`Session.wait`), never by sleeping, so a ten-minute experiment takes
milliseconds on the simulated rig and ten minutes at the rig, and a prompt of any
length loses no sample. :meth:`Session.record` waits for a labelled *segment* and logs
its sample range in the event log (instrument ``protocol``), which is how the analysis
finds it again in the file (:func:`protocols.segments.read_segments`).

:class:`RunControl` is the caller's handle: abort, pause and resume from any thread,
progress and live blocks as callbacks (the CLI's bar, the GUI's scope).
"""

import contextlib
import json
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from drivers.interfaces import (
    DAQ,
    Block,
    CommunicationError,
    DataLossError,
    InterlockError,
    LinkEvent,
)
from labgyro.acquisition import Acquisition
from labgyro.operator import Prompt
from labgyro.rig import Rig
from labgyro.storage.schema import Event
from labgyro.storage.writer import RunWriteError, RunWriter
from protocols.input_range import InputRangeWatch, first_clip_note

#: The event log's name for the protocol's own entries (segments, notes).
PROTOCOL_INSTRUMENT = "protocol"
#: Memory the run writer may hold for a slow disk before the run fails, bytes.
WRITER_MEMORY_BUDGET = 64 << 20
#: How often a paused run looks for Resume, STOP or Abort, s of wall time.
PAUSE_POLL_S = 0.05


class RunAborted(Exception):
    """The run was aborted (STOP, Abort, closed window): the rig is made safe, data kept."""


class StepPaused(Exception):
    """A pause interrupted a step; the run holds, then performs the step again from its start."""


@dataclass(eq=False)
class RunControl:
    """Abort, pause and resume a run from any thread, and follow it.

    Attributes:
        on_progress: called with (fraction done 0..1, what is being done).
        on_block: called with each acquired Block (live views), on the acquisition's
            thread: it must not block.
        on_note: called with each line of the run's log.
        on_run_file: called with the run file's path once it is created, before the run
            acquires anything.
        on_record: called with each structured record the protocol logs
            (:meth:`Session.log_record`, decoded JSON), on the protocol's thread: a live
            view of what it measures (a loop's updates). It must not block.
    """

    on_progress: Callable[[float, str], None] | None = None
    on_block: Callable[[Block], None] | None = None
    on_note: Callable[[str], None] | None = None
    on_run_file: Callable[[Path], None] | None = None
    on_record: Callable[[dict[str, Any]], None] | None = None
    _abort: threading.Event = field(default_factory=threading.Event)
    _pause: threading.Event = field(default_factory=threading.Event)
    reason: str = ""

    def abort(self, reason: str = "aborted by the operator") -> None:
        """Ask the run to stop at the next block or step (returns at once)."""
        self.reason = self.reason or reason
        self._abort.set()

    @property
    def aborted(self) -> bool:
        """Whether an abort was asked for."""
        return self._abort.is_set()

    def pause(self) -> None:
        """Hold the run: a waiting step is interrupted (and done again on resume), otherwise
        the run holds at the next step boundary. Acquisition goes on; STOP still works."""
        self._pause.set()

    def resume(self) -> None:
        """Go on from where the run held (the interrupted step from its start)."""
        self._pause.clear()

    @property
    def paused(self) -> bool:
        """Whether a pause is asked for."""
        return self._pause.is_set()


class Session:
    """What a protocol's steps use during a run; made by :func:`protocols.base.run_protocol`."""

    def __init__(
        self,
        rig: Rig,
        writer: RunWriter | None,
        control: RunControl,
        planned_s: float,
        *,
        daq: DAQ | None = None,
    ) -> None:
        """``daq``: where samples come from, the rig's DAQ unless a protocol brings its own
        (a computed source, whose time is virtual)."""
        self.rig = rig
        self.control = control
        self.daq = daq if daq is not None else rig.daq
        demand, release = rig.pacing() if daq is None else (lambda index: None, None)
        self.acquisition = Acquisition(
            self.daq, demand=demand, release=release, throttle=self._writer_has_room
        )
        self._writer = writer
        self._planned_s = max(planned_s, 1e-9)
        self._label = ""
        self._step_start = 0
        self.rate = self.daq.rate
        self.channel_names = tuple(channel.name for channel in self.daq.channels)
        self.input_range = InputRangeWatch(self.daq.channels)
        self._link_lost: CommunicationError | None = None
        self._records: list[dict[str, Any]] = []

    # -- acquisition -----------------------------------------------------------------------

    def _writer_has_room(self, timeout: float) -> bool:
        """On virtual time: whether the run writer has room for more (half its budget free)."""
        writer = self._writer
        if writer is None or writer.memory_budget is None:
            return True
        return writer.wait_for_room(writer.memory_budget // 2, timeout)

    def start(self) -> None:
        """Start the acquisition (index 0 of the run file) and its subscribers."""
        if self._writer is not None:
            self.acquisition.subscribe(self._writer.append_block)
        self.acquisition.subscribe(self._watch_input_range)
        if self.control.on_block is not None:
            self.acquisition.subscribe(self.control.on_block)
        self.acquisition.subscribe(lambda block: self._report())
        if self.daq is self.rig.daq:
            self.rig.acquisition = self.acquisition
        self.rig.link_listeners.append(self._on_link)
        self.acquisition.start()

    def stop(self) -> None:
        """Stop the acquisition and the DAQ; raises what stopping the DAQ raised."""
        try:
            self.acquisition.stop()
        finally:
            if self._on_link in self.rig.link_listeners:
                self.rig.link_listeners.remove(self._on_link)
            if self.rig.acquisition is self.acquisition:
                self.rig.acquisition = None

    def _on_link(self, event: "LinkEvent") -> None:
        """A link lost during the run fails it at the next check, even once it is back:
        the reconnect put the instrument in its safe settings, not the run's."""
        if event.state == "lost" and self._link_lost is None:
            self._link_lost = CommunicationError(
                event.instrument,
                "link",
                f"the link was lost during the run ({event.detail})",
                "plug the cable back in (the next command reconnects, with the instrument "
                "at its safe settings), then run the protocol again",
            )

    @property
    def acquired_s(self) -> float:
        """Rig time acquired so far, s."""
        return self.acquisition.next_index / self.rate

    def record(
        self, duration: float, label: str, *, keep: bool = False, **tags: Any
    ) -> np.ndarray | None:
        """Acquire ``duration`` s as segment ``label`` (tags: its setpoints, SI).

        With ``keep``, returns the samples, (samples x channels) calibrated values in the
        columns of :attr:`channel_names`; else None (the run file has them, and a long
        record then takes no memory).
        """
        if keep:
            start, data = self.collect(duration)
            self.mark(label, start, start + data.shape[0], **tags)
            return data
        start = self.index
        stop = start + self._samples(duration)
        self._wait_until(stop)
        self.mark(label, start, stop, **tags)
        return None

    def collect(self, duration: float) -> tuple[int, np.ndarray]:
        """Acquire the next ``duration`` s and keep it: (index of its first sample, the
        samples, (samples x channels) calibrated values in :attr:`channel_names` order).

        The samples are subscribed to before the first index is taken, so none passes
        unseen; fewer than asked is a DataLossError naming the gap.
        """
        samples = self._samples(duration)
        start, kept = self.acquisition.collect(samples)
        try:
            self._wait_until(start + samples)
        except BaseException:
            with contextlib.suppress(DataLossError):
                kept()  # the keeper unsubscribes; what the interruption raised stands
            raise
        return start, kept()

    @property
    def index(self) -> int:
        """Index of the sample the rig takes now (what a segment starting now starts at)."""
        return self.acquisition.next_index

    def mark(self, label: str, start: int, stop: int, **tags: Any) -> None:
        """Log samples [start, stop) as segment ``label`` with ``tags`` (SI values)."""
        if self._writer is not None:  # a row of the run file's segment table, then the log
            self._writer.log_segment(label, start, stop, tags)
        self.log_record(segment=label, start=start, stop=stop, **tags)

    def log_record(self, **record: Any) -> None:
        """A structured record (JSON, SI values) in the event log, as the ``protocol``.

        Read back with :func:`protocols.segments.protocol_records`; the analysis of a
        stored run finds what the protocol measured or marked there.
        """
        text = json.dumps(record, sort_keys=True)
        self.rig.log(PROTOCOL_INSTRUMENT, text)
        self._records.append(json.loads(text))
        if self.control.on_record is not None:
            self.control.on_record(self._records[-1])

    def records(self, key: str) -> list[dict[str, Any]]:
        """The records this run logged so far that carry ``key``, oldest first.

        As the run file holds them (decoded JSON): what a later step reads of an earlier
        step's readings, e.g. ``records("check")``.
        """
        return [record for record in self._records if key in record]

    def wait(self, duration: float) -> None:
        """Let ``duration`` s of rig time pass, recording it (no segment)."""
        self._wait_until(self.index + self._samples(duration))

    def wait_for(
        self, condition: Callable[[], bool], timeout: float, what: str, remedy: str
    ) -> None:
        """Wait block by block until ``condition()``; InterlockError after ``timeout`` s."""
        deadline = self.index + self._samples(timeout)
        while not condition():
            if self.index >= deadline:
                raise InterlockError("rig", what, f"not reached within {timeout:g} s", remedy)
            self._wait_until(self.index + 1)

    def wait_at_prompt(self, duration: float) -> None:
        """Let ``duration`` s of rig time pass while a prompt is open (only an abort ends it)."""
        self.acquisition.wait_until(self.index + self._samples(duration), self.check_abort)

    def _samples(self, duration: float) -> int:
        return max(0, round(duration * self.rate))

    def _wait_until(self, index: int) -> None:
        self.acquisition.wait_until(index, self._check_while_waiting)

    def _check_while_waiting(self) -> None:
        self.check_abort()
        if self.control.paused:
            raise StepPaused()

    def _watch_input_range(self, block: Block) -> None:
        for channel, index in self.input_range.add(block):
            self.note(first_clip_note(channel, index))

    # -- steps and pauses ------------------------------------------------------------------

    def begin_step(self) -> None:
        """A step starts now: what a pause during it makes void starts here."""
        self._step_start = self.index

    def hold_while_paused(self) -> None:
        """While a pause is asked for: log ``pause``, keep acquiring, then log ``resume``.

        The records carry sample indices: ``{"pause": N, "void_from": S}`` (samples from S,
        where the interrupted step began, are not used by the analysis) and
        ``{"resume": M}``. STOP and Abort end the hold (RunAborted).
        """
        if not self.control.paused:
            return
        self.log_record(pause=self.index, void_from=self._step_start)
        self.note("paused: acquisition goes on; the interrupted step runs again on resume")
        while self.control.paused:
            self.check_abort()
            if self.acquisition.free_running:
                time.sleep(PAUSE_POLL_S)
                self.acquisition.check()
            else:  # virtual time: the world runs on at the wall clock's pace while held
                self.acquisition.wait_until(self.index + max(1, self._samples(PAUSE_POLL_S)))
                time.sleep(PAUSE_POLL_S)
        self.log_record(resume=self.index)
        self.note("resumed")
        self.begin_step()

    # -- the rest ------------------------------------------------------------------------

    def ask(self, prompt: Prompt) -> None:
        """Ask the operator; InterlockError when declined (the run then stops, rig safe)."""
        self.check_abort()
        self.note(f"operator: {prompt.title}: {prompt.instruction}")
        if not self.rig.ask(prompt):
            raise InterlockError(
                "operator", prompt.title, "declined by the operator", "run the protocol again"
            )

    def note(self, text: str) -> None:
        """A line in the run's log and its event log."""
        self._label = text
        self.log_record(note=text)
        if self.control.on_note is not None:
            self.control.on_note(text)
        self._report()

    def check_abort(self) -> None:
        """Raise RunAborted when an abort was asked for (or STOP latched), and the
        acquisition's failure when it stopped."""
        if self._link_lost is not None:
            raise self._link_lost
        if self.control.aborted or self.rig.stop_latched:
            raise RunAborted(self.control.reason or f"STOP latched: {self.rig.inhibit.reason}")
        self.acquisition.check()

    def log_event(self, event: Event) -> None:
        """The event-log sink of the rig during the run.

        A failed writer is not the instrument's failure: the event is dropped here, and
        the run stops at its next block with the writer's error.
        """
        if self._writer is not None:
            with contextlib.suppress(RunWriteError):
                self._writer.log_event(event)

    def _report(self) -> None:
        if self.control.on_progress is not None:
            fraction = min(1.0, self.acquired_s / self._planned_s)
            self.control.on_progress(fraction, self._label)
