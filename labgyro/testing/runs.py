"""The ``run`` and ``truth`` fixtures: a protocol run on the test's rig, and the world's truth.

``run(protocol, **parameters)`` does what ``labgyro run PROTOCOL --param NAME=VALUE ...``
does on that rig (the dry run and its rehearsal, the run, the safe state, the analysis)
and returns a :class:`StoredRun`: ``status`` and ``results`` as ``labgyro run --json``
prints them, the :class:`~protocols.base.RunOutcome`, and its run file read back. A
protocol or parameter that does not exist fails the test in one line naming the known
ones, before anything is built or moved; any other refusal (a :class:`PlanError` of the
dry run, a value out of range) is raised as ``labgyro run`` would report it.
"""

from pathlib import Path
from typing import Any

import pytest

from drivers.interfaces import Block, SafeStateError
from labgyro.commands import json_ready
from labgyro.errors import InputError
from labgyro.rig import Rig
from labgyro.storage.reader import RunReader
from labgyro.storage.schema import Event
from protocols.base import Protocol, RunOutcome, run_protocol
from protocols.registry import PROTOCOLS
from protocols.segments import Segment, read_segments
from protocols.session import RunControl


class StoredRun:
    """One run of the ``run`` fixture: how it ended and what its run file holds.

    Attributes:
        status: ``complete``, ``aborted`` or ``failed`` (the run file's status).
        results: the analysis's summary as ``labgyro run --json`` prints it ({} unless
            the run completed and was analysed).
        outcome: the :class:`~protocols.base.RunOutcome`.
        unsafe: the SafeStateError of a run that could not make the rig safe, or None
            (the run file was closed first; its status is then ``failed``).
    """

    def __init__(self, outcome: RunOutcome, unsafe: SafeStateError | None = None) -> None:
        self.outcome, self.unsafe = outcome, unsafe
        self.status: str = outcome.status.value
        summary = outcome.result.summary if outcome.result is not None else {}
        self.results: dict[str, Any] = json_ready(summary)
        self._reader: RunReader | None = None

    @property
    def reason(self) -> str:
        """Why it did not complete, or what a complete run warns of ("" if nothing)."""
        return self.outcome.reason

    @property
    def run_file(self) -> Path | None:
        """The run file (None for a protocol that records nothing)."""
        return self.outcome.run_file

    @property
    def reader(self) -> RunReader:
        """The run file, open for reading (closed after the test)."""
        if self._reader is None:
            if self.run_file is None:
                raise InputError(f"the {self.outcome.protocol} run wrote no run file")
            self._reader = RunReader(self.run_file)
        return self._reader

    def segments(self, label: str | None = None) -> list[Segment]:
        """The segments the protocol recorded (those labelled ``label``), in order."""
        return read_segments(self.reader, label)

    def segment_samples(self, segment: Segment) -> Block:
        """The samples of ``segment`` (calibrated, in the channels' units)."""
        return self.reader.samples_at(segment.start, segment.stop)

    def events(self, instrument: str = "") -> list[Event]:
        """The run's event log (the entries of instruments named starting ``instrument``)."""
        return [e for e in self.reader.events() if e.instrument.startswith(instrument)]

    def samples(self, start_s: float | None = None, stop_s: float | None = None) -> Block:
        """Every sample stored, or those between ``start_s`` and ``stop_s`` of run time."""
        return self.reader.samples(start_s, stop_s)

    def close(self) -> None:
        """Close the run file if it was opened."""
        if self._reader is not None:
            self._reader.close()
            self._reader = None

    def __repr__(self) -> str:
        return f"<StoredRun {self.outcome.protocol} {self.status}: {self.run_file}>"


class ProtocolRunner:
    """``run(protocol, parameters=None, /, *, control=None, **named)`` on one rig.

    ``protocol``: a name (built-in or plug-in) or a Protocol. ``parameters`` and
    ``named``: values as the CLI's ``--param`` takes them (``rates="0,180deg/s"``) or in
    SI. ``control``: a RunControl (abort, pause, ``on_block``). Run files go to a folder
    of the test's.
    """

    def __init__(self, rig: Rig, directory: Path) -> None:
        self.rig, self.directory = rig, directory
        self.runs: list[StoredRun] = []

    def __call__(
        self,
        protocol: str | Protocol,
        parameters: dict[str, Any] | None = None,
        /,
        *,
        control: RunControl | None = None,
        **named: Any,
    ) -> StoredRun:
        chosen = _protocol(protocol)
        given = {**(parameters or {}), **named}
        known = [parameter.name for parameter in chosen.parameters]
        unknown = [name for name in given if name not in known]
        if unknown:
            pytest.fail(
                f"protocol {chosen.name} has no parameter {unknown[0]!r}; its parameters: "
                f"{', '.join(known) or 'none'}",
                pytrace=False,
            )
        control = control if control is not None else RunControl()
        told, files = control.on_run_file, []

        def on_run_file(path: Path) -> None:
            files.append(path)
            if told is not None:
                told(path)

        control.on_run_file, unsafe = on_run_file, None
        try:
            outcome = run_protocol(
                chosen, self.rig, given, directory=self.directory, control=control
            )
        except SafeStateError as error:
            unsafe, outcome = error, _unsafe_outcome(chosen.name, files[-1], error)
        finally:
            control.on_run_file = told
        stored = StoredRun(outcome, unsafe)
        self.runs.append(stored)
        return stored

    def close(self) -> None:
        """Close every run file opened for reading."""
        for stored in self.runs:
            stored.close()


def _protocol(protocol: str | Protocol) -> Protocol:
    if isinstance(protocol, Protocol):
        return protocol
    if isinstance(protocol, str) and protocol in PROTOCOLS:
        return PROTOCOLS[protocol]
    pytest.fail(
        f"unknown protocol {protocol!r}; known: {', '.join(PROTOCOLS)} (plug-ins included)",
        pytrace=False,
    )


def _unsafe_outcome(protocol: str, run_file: Path, error: SafeStateError) -> RunOutcome:
    """The outcome of a run whose end found the rig unsafe, from its (closed) run file."""
    with RunReader(run_file) as reader:
        status, reason = reader.status, reader.reason
    return RunOutcome(protocol, status, run_file, reason, error=error)


def truth_of(world: Any, rate_rad_s: float = 0.0) -> dict[str, Any]:
    """``labgyro sim info --json --rate RATE``'s document, from ``world``."""
    from labgyro.commands.sim import truth_document

    return json_ready(truth_document(world.truth(rate_rad_s)))
