"""The ``wire`` fixture: the bytes each serial instrument's simulator receives and answers.

Every command a simulator answers is recorded as an :class:`Exchange`: the command's
bytes as they arrived, terminator included, and the reply's bytes as the simulator
produced them (a link fault acts on them after). From the fixture's start: the rig's own
opening exchanges came before. ``wire.exchanges("generator")`` lists them;
``wire.sent`` and ``wire.replied`` join them into the byte streams each way.

``with wire.expect("generator", pairs): ...`` checks the exchanges made inside the block
the way PyMeasure's ``expected_protocol`` checks an instrument's: ``pairs`` is the list
of ``(command, reply)`` in order, every one must come and nothing else. Unlike
PyMeasure's, the bytes are exact (terminators included, as a transcript holds them),
text is Latin-1, a reply of None is no reply, a reply of ``...`` is any reply, and an
item ``...`` stands for any number of exchanges (so a long run can be checked for the
commands that matter). ``pairs`` may be a transcript file instead (JSON lines, as
``labgyro rig check --transcript`` writes them; :mod:`drivers.transcripts`): its
exchanges of that instrument are the expected sequence.
"""

import contextlib
import threading
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from types import EllipsisType
from typing import Any

import pytest

from drivers.transcripts import read_transcript
from labgyro.instruments import roles
from labgyro.rig import Rig
from labgyro.wrappers import unwrapped

#: An expected exchange: (command, reply); a reply ``...`` is any reply, None is none.
Expected = tuple[bytes | str, bytes | str | EllipsisType | None]


@dataclass(frozen=True)
class Exchange:
    """One command a simulator answered: its bytes in, the reply's out, at rig time ``at``."""

    command: bytes
    reply: bytes
    at: float


class Wire:
    """The exchanges of every served serial instrument of one rig (module docstring)."""

    def __init__(self, rig: Rig) -> None:
        self.rig = rig
        self._lock = threading.Lock()
        self._exchanges: dict[str, list[Exchange]] = {}
        self._listeners = {}
        for name, link in rig.links.items():
            simulator = getattr(link, "simulator", None)
            if simulator is None:  # the DAQ: a library, not a wire
                continue
            self._exchanges[name] = []
            self._listeners[name] = self._recorder(name)
            simulator.listeners.append(self._listeners[name])

    def _recorder(self, name: str) -> Any:
        clock, log = self.rig.clock, self._exchanges[name]

        def record(command: bytes, reply: bytes) -> None:
            with self._lock:
                log.append(Exchange(command, reply, clock.now()))

        return record

    def close(self) -> None:
        """Stop recording."""
        for name, listener in self._listeners.items():
            self.rig.links[name].simulator.listeners.remove(listener)

    # -- what was exchanged --------------------------------------------------------------

    def exchanges(self, instrument: str) -> list[Exchange]:
        """Every exchange of ``instrument`` (a section or a served link's name) so far."""
        name = self._name(instrument)
        with self._lock:
            return list(self._exchanges[name])

    def sent(self, instrument: str) -> bytes:
        """Every byte the simulator of ``instrument`` received, in order."""
        return b"".join(exchange.command for exchange in self.exchanges(instrument))

    def replied(self, instrument: str) -> bytes:
        """Every byte the simulator of ``instrument`` answered, in order."""
        return b"".join(exchange.reply for exchange in self.exchanges(instrument))

    def commands(self, instrument: str) -> list[bytes]:
        """The commands ``instrument``'s simulator received, terminators included."""
        return [exchange.command for exchange in self.exchanges(instrument)]

    # -- expectations --------------------------------------------------------------------

    @contextlib.contextmanager
    def expect(
        self,
        instrument: str,
        expected: Sequence[Expected | EllipsisType] | Path | str,
        *,
        transcript_instrument: str | None = None,
    ) -> Iterator[None]:
        """Inside the block, ``instrument`` must exchange exactly ``expected`` (see module).

        ``expected``: (command, reply) pairs and ``...`` items, or a transcript file whose
        exchanges of the instrument (named starting ``transcript_instrument``, default
        the driver's MODEL, e.g. ``SRS DS345``) are expected.
        """
        name = self._name(instrument)
        pattern = self._pattern(name, expected, transcript_instrument)
        with self._lock:
            first = len(self._exchanges[name])
        yield
        with self._lock:
            seen = [(e.command, e.reply) for e in self._exchanges[name][first:]]
        problem = mismatch(pattern, seen)
        if problem:
            raise AssertionError(f"wire.expect({instrument!r}): {problem}")

    def _pattern(
        self, name: str, expected: Any, transcript_instrument: str | None
    ) -> list[tuple[bytes, Any] | EllipsisType]:
        if isinstance(expected, str | Path):
            section = next(s for s, role in roles().items() if role.name == name)
            driver = unwrapped(self.rig.instrument(section))
            prefix = transcript_instrument or getattr(driver, "MODEL", "")
            return list(read_transcript(expected, prefix))
        pattern: list[tuple[bytes, Any] | EllipsisType] = []
        for item in expected:
            if item is Ellipsis:
                pattern.append(Ellipsis)
                continue
            command, reply = item
            if command is None:
                pytest.fail(
                    "wire.expect: a simulator sees no read without a command; give every "
                    "pair a command",
                    pytrace=False,
                )
            pattern.append((_bytes(command), reply if reply is Ellipsis else _bytes(reply)))
        return pattern

    def _name(self, instrument: str) -> str:
        """The served link of ``instrument`` (a section or a link name)."""
        name = instrument
        if name not in self._exchanges and instrument in roles():
            name = roles()[instrument].name
        if name not in self._exchanges:
            served = sorted(s for s, role in roles().items() if role.name in self._exchanges)
            pytest.fail(
                f"wire: no served serial instrument {instrument!r}; served: {', '.join(served)}",
                pytrace=False,
            )
        return name


def _bytes(value: bytes | str | None) -> bytes:
    if value is None:
        return b""
    return value.encode("latin-1") if isinstance(value, str) else bytes(value)


def _matches(expected: tuple[bytes, Any], seen: tuple[bytes, bytes]) -> bool:
    command, reply = expected
    return command == seen[0] and (reply is Ellipsis or reply == seen[1])


def _runs(pattern: list[Any]) -> list[list[tuple[bytes, Any]]]:
    """The literal runs of ``pattern`` between its ``...`` items."""
    runs: list[list[tuple[bytes, Any]]] = [[]]
    for item in pattern:
        if item is Ellipsis:
            runs.append([])
        else:
            runs[-1].append(item)
    return runs


def mismatch(pattern: list[Any], seen: list[tuple[bytes, bytes]]) -> str:
    """Why ``seen`` does not match ``pattern`` ("" when it does).

    Without ``...`` items, the first exchange that differs, or the first missing or extra
    one, is named. With them, each run of pairs between two ``...`` is found at its
    earliest place after the one before; the first run is anchored at the start unless
    the pattern begins with ``...``, the last at the end unless it ends with ``...``.
    """
    runs = _runs(pattern)
    if len(runs) == 1:
        return _exact(runs[0], seen)
    head, *middle, tail = runs
    if not _run_at(head, seen, 0):
        return _exact(head, seen[: len(head)])
    position = len(head)
    last_start = len(seen) - len(tail)
    for run in middle:
        found = next(
            (
                start
                for start in range(position, last_start - len(run) + 1)
                if _run_at(run, seen, start)
            ),
            None,
        )
        if found is None:
            return (
                f"{_shown(run[0])} (and the {len(run) - 1} after it) was not exchanged in order "
                f"after exchange {position}; the {len(seen)} exchanged: {_listing(seen)}"
            )
        position = found + len(run)
    if last_start < position or not _run_at(tail, seen, last_start):
        start = max(position, last_start)
        return _exact(tail, seen[start:], start)
    return ""


def _run_at(run: list[tuple[bytes, Any]], seen: list[tuple[bytes, bytes]], start: int) -> bool:
    return start + len(run) <= len(seen) and all(
        _matches(expected, seen[start + k]) for k, expected in enumerate(run)
    )


def _exact(
    expected: list[tuple[bytes, Any]], seen: list[tuple[bytes, bytes]], first: int = 0
) -> str:
    """Why ``seen`` (exchanges from number ``first`` on) is not exactly ``expected``."""
    for index, (want, got) in enumerate(zip(expected, seen, strict=False)):
        if not _matches(want, got):
            return f"exchange {first + index}: expected {_shown(want)}, got {_shown(got)}"
    if len(seen) < len(expected):
        missing = expected[len(seen) :]
        return (
            f"{len(missing)} expected exchange(s) never came, from {_shown(missing[0])} "
            f"(after exchange {first + len(seen) - 1})"
        )
    if len(seen) > len(expected):
        extra = seen[len(expected) :]
        return (
            f"{len(extra)} unexpected exchange(s) after exchange {first + len(expected) - 1}: "
            f"{_listing(extra)}"
        )
    return ""


def _shown(pair: tuple[bytes, Any]) -> str:
    command, reply = pair
    return f"({command!r}, {'...' if reply is Ellipsis else repr(reply)})"


def _listing(seen: list[tuple[bytes, bytes]], most: int = 12) -> str:
    shown = ", ".join(_shown(pair) for pair in seen[:most])
    return shown + (f", ... ({len(seen) - most} more)" if len(seen) > most else "")
