"""The ``faults`` fixture: out-of-band faults of the simulated rig, at once or at a rig time.

Link faults act on a served instrument's link (:class:`sim_backends.faults.LinkFaults`),
never by a command on the wire; the names are those of ``labgyro sim serve --faults``:

========================  =======================================================
``drop(name)``            the port is lost (the driver's port fails); ``restore``
                          brings it back, and the driver reopens it
``stall(name)``           commands are acted on, replies are dropped (a timeout)
``delay(name, seconds)``  every reply leaves ``seconds`` of wall time late
``garble(name)``          reply bytes arrive as garbage (high bit set), framing kept
``clear(name)``           every fault of that link ended (``clear()``: of all)
``overflow()``            the DAQ's next read finds its buffer overflowed
``saturate_probes(v)``    the probes' voltage shifted by ``v`` V (they clip)
========================  =======================================================

``name`` is the instrument's rig-file section (``table``, ``generator``) or its served
link's name (``rate_table``). ``at=T`` injects the fault once the world reaches rig time
``T`` s (the rig's clock, ``sim_rig.clock.now()``), on the thread advancing the world,
at the first block past ``T``; without ``at`` it is injected at once. :attr:`injected`
lists what was done and when.
"""

import threading
import warnings
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import pytest

from labgyro.instruments import roles
from labgyro.rig import Rig


@dataclass(frozen=True)
class Injected:
    """A fault that was injected: at rig time ``at`` (s), on ``link``, ``action``."""

    at: float
    link: str
    action: str


class Faults:
    """The faults of one simulated rig (see the module docstring)."""

    def __init__(self, rig: Rig) -> None:
        self.rig = rig
        self.injected: list[Injected] = []
        self._scheduled: list[tuple[float, int, str, str, Callable[[], None]]] = []
        self._lock = threading.Lock()
        rig.world.after_advance.append(self._due)

    # -- link faults ---------------------------------------------------------------------

    def drop(self, instrument: str, *, at: float | None = None) -> None:
        """Lose ``instrument``'s port (its driver's port fails until :meth:`restore`)."""
        self._link_fault(instrument, "drop", at, lambda faults: faults.drop())

    def restore(self, instrument: str, *, at: float | None = None) -> None:
        """Bring a dropped port back (the driver reopens it on its next command)."""
        self._link_fault(instrument, "restore", at, lambda faults: faults.restore())

    def stall(self, instrument: str, *, at: float | None = None) -> None:
        """Drop every reply (the instrument still acts on the commands)."""
        self._link_fault(instrument, "stall", at, lambda faults: faults.stall(True))

    def delay(self, instrument: str, seconds: float, *, at: float | None = None) -> None:
        """Send every reply ``seconds`` (wall time) late; 0 ends the fault."""
        self._link_fault(
            instrument, f"delay {seconds:g} s", at, lambda faults: faults.delay(seconds)
        )

    def garble(self, instrument: str, *, at: float | None = None) -> None:
        """Garble every reply's bytes (not its framing)."""
        self._link_fault(instrument, "garble", at, lambda faults: faults.garble(True))

    def clear(self, instrument: str | None = None, *, at: float | None = None) -> None:
        """End every fault of ``instrument`` (of every link and the DAQ without one)."""
        names = [self._link(instrument)] if instrument is not None else list(self.rig.links)
        for name in names:
            self._schedule(name, "clear", at, self.rig.links[name].faults.clear)

    # -- the DAQ -------------------------------------------------------------------------

    def overflow(self, *, at: float | None = None) -> None:
        """The DAQ's next read finds its buffer overflowed (DAQmx -200279)."""
        self._schedule("daq", "overflow", at, self.rig.links["daq"].inject_overflow)

    def saturate_probes(self, shift_v: float, *, at: float | None = None) -> None:
        """Shift every probe's voltage by ``shift_v`` V (a drifting gap); 0 ends it."""
        card = self.rig.links["daq"]
        self._schedule(
            "daq", f"probes shifted {shift_v:g} V", at, lambda: card.saturate_probes(shift_v)
        )

    # -- scheduling ----------------------------------------------------------------------

    @property
    def pending(self) -> list[tuple[float, str, str]]:
        """Faults not yet injected: (rig time, link, action)."""
        with self._lock:
            return [(at, link, action) for at, _, link, action, _ in self._scheduled]

    def close(self) -> None:
        """Stop injecting; a warning names any fault whose rig time never came."""
        self.rig.world.after_advance.remove(self._due)
        for at, link, action in self.pending:
            warnings.warn(
                f"faults: {link} {action} at rig time {at:g} s was never injected (the test "
                f"ended at {self.rig.clock.now():g} s)",
                stacklevel=1,
            )

    def _link_fault(
        self, instrument: str, action: str, at: float | None, act: Callable[[Any], None]
    ) -> None:
        name = self._link(instrument)
        faults = self.rig.links[name].faults
        self._schedule(name, action, at, lambda: act(faults))

    def _link(self, instrument: str) -> str:
        """The served link of ``instrument`` (a section or a link name)."""
        links = self.rig.links
        name = instrument
        if name not in links and instrument in roles():
            name = roles()[instrument].name
        if name == "daq" or name not in links:
            served = sorted(set(links) - {"daq"})
            sections = sorted(s for s, role in roles().items() if role.name in served)
            pytest.fail(
                f"faults: no served instrument {instrument!r}; served: {', '.join(sections)}",
                pytrace=False,
            )
        return name

    def _schedule(self, link: str, action: str, at: float | None, act: Callable[[], None]) -> None:
        now = self.rig.clock.now()
        if at is None:
            self._inject(now, link, action, act)
            return
        if at < now:
            pytest.fail(
                f"faults: {link} {action} at rig time {at:g} s, which has passed (the rig is "
                f"at {now:g} s)",
                pytrace=False,
            )
        with self._lock:
            self._scheduled.append((at, len(self._scheduled), link, action, act))
            self._scheduled.sort(key=lambda entry: entry[:2])

    def _due(self, time: float) -> None:
        """The world advanced to ``time``: inject every fault due by then, in order."""
        while True:
            with self._lock:
                if not self._scheduled or self._scheduled[0][0] > time:
                    return
                _, _, link, action, act = self._scheduled.pop(0)
            self._inject(time, link, action, act)

    def _inject(self, time: float, link: str, action: str, act: Callable[[], None]) -> None:
        act()
        self.injected.append(Injected(time, link, action))
