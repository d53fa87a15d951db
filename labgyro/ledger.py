"""The rig's ledger: what each instrument was told, by whom and when, and what it last read.

Every call that passes through the rig (:class:`labgyro.wrappers.CommandPath`) is entered
here: commands (anything that is not a read) with their arguments, who gave them (a run,
the GUI's manual panels, STOP, a reconnect) and the rig time, and the values that reads
returned. The GUI's banner and instruments table, the run file and ``rig check`` show an
instrument's state from here, so no view keeps a belief of its own.

The *commanded state* of an instrument is folded from its commands by its role's rules
(:mod:`labgyro.instruments.commanded`): the generator's output and modulation, the
table's motion and limits, the shaker's mode. A command the rules do not know is shown
as the last command as it was given.
"""

import threading
from collections import deque
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field, replace
from types import MappingProxyType
from typing import Any

#: Commands kept per instrument (the newest last).
HISTORY = 200
#: Who commands when no one said (a script using the rig directly).
UNNAMED = "a script"


@dataclass(frozen=True)
class Command:
    """One command that passed through the rig.

    Attributes:
        section: the instrument's rig-file section (``generator``).
        method: the method called (``linear_sweep``).
        arguments: its arguments by parameter name (SI, as the interface takes them).
        by: who gave it (``run frequency-sweep``, ``GUI generator panel``, ``STOP``).
        at: rig time it was given, s.
        outcome: ``sent``, then ``done``, or ``refused: ...`` / ``failed: ...``.
    """

    section: str
    method: str
    arguments: Mapping[str, Any]
    by: str
    at: float
    outcome: str = "sent"

    @property
    def text(self) -> str:
        """The call as written: ``linear_sweep(start=5.0, stop=15.0, rate=0.01)``."""
        parts = ", ".join(f"{name}={_shown(value)}" for name, value in self.arguments.items())
        return f"{self.method}({parts})"

    @property
    def failed(self) -> bool:
        """Whether it was refused or failed (the instrument may not have acted on it)."""
        return self.outcome.startswith(("refused", "failed"))


def _shown(value: Any) -> str:
    return f"{value:.6g}" if isinstance(value, float) else repr(value)


@dataclass(frozen=True)
class Reading:
    """A value a read returned: ``name`` (the method), ``value``, at rig time ``at``, s."""

    name: str
    value: Any
    at: float


@dataclass(frozen=True)
class InstrumentView:
    """What the ledger knows of one instrument.

    Attributes:
        section: its rig-file section.
        commanded: its commanded state, by aspect (see :mod:`labgyro.instruments.commanded`).
        last: the newest command, or None.
        readings: the newest value of each read, by method name.
    """

    section: str
    commanded: Mapping[str, Any]
    last: Command | None
    readings: Mapping[str, Reading]


#: Folds one command into an instrument's commanded state: (state, command) -> new state.
Fold = Callable[[dict[str, Any], Command], dict[str, Any]]


@dataclass
class _Entry:
    fold: Fold
    state: dict[str, Any] = field(default_factory=dict)
    history: deque = field(default_factory=lambda: deque(maxlen=HISTORY))
    readings: dict[str, Reading] = field(default_factory=dict)


class Ledger:
    """The rig's one record of commands and readings (thread-safe; see the module docstring).

    ``folds``: each instrument section's fold of its role. ``listeners`` are told of every
    change with the section's new :class:`InstrumentView`, and ``on_settled`` of every
    command once its outcome is known, on the caller's thread: they must return at once
    (queue, or set a flag).
    """

    def __init__(self, folds: Mapping[str, Fold], clock: Callable[[], float]) -> None:
        self._entries = {section: _Entry(fold) for section, fold in folds.items()}
        self._clock = clock
        self._lock = threading.Lock()
        self._who = threading.local()
        self.listeners: list[Callable[[InstrumentView], None]] = []
        self.on_settled: list[Callable[[Command], None]] = []

    # -- who commands ------------------------------------------------------------------------

    @property
    def actor(self) -> str:
        """Who is commanding on this thread."""
        return getattr(self._who, "name", UNNAMED)

    def acting_as(self, who: str) -> "_Acting":
        """A ``with`` block in which this thread's commands are entered as ``who``'s."""
        return _Acting(self, who)

    # -- entries -----------------------------------------------------------------------------

    def commanded(self, section: str, method: str, arguments: Mapping[str, Any]) -> Command:
        """Enter a command as being sent now; returns it, for :meth:`settle`."""
        command = Command(
            section, method, MappingProxyType(dict(arguments)), self.actor, self._clock()
        )
        entry = self._entries.get(section)
        if entry is not None:
            with self._lock:
                entry.history.append(command)
                view = self._view(section, entry)
            self._tell(view)
        return command

    def settle(self, command: Command, outcome: str) -> None:
        """The ``outcome`` of ``command``: ``done``, ``refused: ...`` (nothing was sent) or
        ``failed: ...`` (sent, and it may have acted). All but a refusal change the state."""
        entry = self._entries.get(command.section)
        if entry is None:
            return
        settled = replace(command, outcome=outcome)
        with self._lock:
            for index in range(len(entry.history) - 1, -1, -1):
                if entry.history[index] is command:
                    entry.history[index] = settled
                    break
            else:
                entry.history.append(settled)
            if not outcome.startswith("refused"):
                entry.state = entry.fold(dict(entry.state), settled)
            view = self._view(command.section, entry)
        self._tell(view)
        for observer in list(self.on_settled):
            observer(settled)

    def read(self, section: str, name: str, value: Any) -> None:
        """Enter the value a read returned."""
        entry = self._entries.get(section)
        if entry is None:
            return
        with self._lock:
            entry.readings[name] = Reading(name, value, self._clock())
            view = self._view(section, entry)
        self._tell(view)

    # -- views -------------------------------------------------------------------------------

    def view(self, section: str) -> InstrumentView:
        """What the ledger knows of ``section``'s instrument now."""
        with self._lock:
            return self._view(section, self._entries[section])

    def history(self, section: str) -> tuple[Command, ...]:
        """``section``'s commands, oldest first (at most :data:`HISTORY`)."""
        with self._lock:
            return tuple(self._entries[section].history)

    @property
    def sections(self) -> tuple[str, ...]:
        """The instruments the ledger keeps, by section."""
        return tuple(self._entries)

    def _view(self, section: str, entry: _Entry) -> InstrumentView:
        last = entry.history[-1] if entry.history else None
        return InstrumentView(
            section,
            MappingProxyType(dict(entry.state)),
            last,
            MappingProxyType(dict(entry.readings)),
        )

    def _tell(self, view: InstrumentView) -> None:
        for listener in list(self.listeners):
            listener(view)


class _Acting:
    """See :meth:`Ledger.acting_as`; nests (the outer name comes back at the end)."""

    def __init__(self, ledger: Ledger, who: str) -> None:
        self._ledger, self._who = ledger, who
        self._before: str | None = None

    def __enter__(self) -> None:
        local = self._ledger._who
        self._before = getattr(local, "name", None)
        local.name = self._who

    def __exit__(self, *exc_info: object) -> None:
        local = self._ledger._who
        if self._before is None:
            del local.name
        else:
            local.name = self._before
