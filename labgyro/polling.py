"""Live readings for the ledger: the table's rate and position, the shaker's state, polled.

:class:`Poller` reads, on a thread of its own, every ``interval_s`` of wall time, the
table's ``position()`` and ``rate()`` and the shaker's ``state()`` through the rig. They
are reads, so they pass while STOP is latched, and each goes through the instrument's
transport lock between a protocol's exchanges: at the default 0.5 s a 1291BR spends
about two exchanges a second on them, so a run's command waits at most one exchange
(tens of milliseconds at 9600 baud) for a poll. The values land in the rig's
:class:`~labgyro.ledger.Ledger`, where the GUI's banner and instruments table read them,
during runs as between them. A read that fails is skipped (the run or the GUI reports
the instrument's failure); the next poll tries again.
"""

import contextlib
import threading

from drivers.interfaces import InstrumentError

#: Seconds of wall time between two polls.
POLL_INTERVAL_S = 0.5
#: The reads polled, by rig section.
POLLED = {"table": ("position", "rate"), "shaker": ("state",)}


class Poller:
    """Polls ``rig``'s reads into its ledger until :meth:`stop` (see the module docstring)."""

    def __init__(self, rig, interval_s: float = POLL_INTERVAL_S) -> None:
        self.rig, self.interval_s = rig, interval_s
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    def start(self) -> "Poller":
        """Start polling; returns self."""
        self._thread = threading.Thread(target=self._poll, name="labgyro poller", daemon=True)
        self._thread.start()
        return self

    def stop(self) -> None:
        """Stop polling and wait for a poll in progress."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join(10.0)

    def poll_once(self) -> None:
        """One round of reads (those of instruments switched off by hand are skipped)."""
        for section, reads in POLLED.items():
            if section in self.rig.powered_off or section not in self.rig.config.instruments:
                continue
            instrument = self.rig.instrument(section)
            for read in reads:
                with contextlib.suppress(InstrumentError):
                    getattr(instrument, read)()

    def _poll(self) -> None:
        while not self._stop.is_set():
            self.poll_once()
            self._stop.wait(self.interval_s)

    def __enter__(self) -> "Poller":
        return self.start()

    def __exit__(self, *exc_info: object) -> None:
        self.stop()
