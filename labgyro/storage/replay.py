"""Offline replay: a stored run served back through the DAQ interface.

:class:`ReplayDAQ` implements ``drivers.interfaces.DAQ`` on a run file, so protocols'
analyses and the GUI run unchanged on recorded data. Blocks have a chosen size, start
at sample index 0 and follow each other without a gap; the last block may be shorter,
and reading past it raises :class:`EndOfReplay`. By default blocks come as fast as they
are asked for; with ``speed`` they come in real time scaled by that factor, waiting
through an injectable clock and sleep (so tests need not wait).
"""

import time
from collections.abc import Callable
from pathlib import Path

from drivers.interfaces import (
    Block,
    Channel,
    InstrumentError,
    InstrumentTimeout,
    InterlockError,
    reads,
    removes_energy,
)
from labgyro.errors import InputError
from labgyro.storage.reader import RunReader


class EndOfReplay(InstrumentError):
    """Every stored sample has been replayed: no further block will come."""


class ReplayDAQ:
    """A DAQ that replays the samples of a stored run (see module docstring).

    Args:
        path: the run file.
        block_samples: samples per block (the last block may have fewer).
        speed: None for as fast as possible; else real time times ``speed`` (> 0):
            2 replays a minute of samples in 30 s.
        clock: monotonic time, s (for real time).
        sleep: waits a number of seconds (for real time).
    """

    def __init__(
        self,
        path: Path,
        *,
        block_samples: int = 1000,
        speed: float | None = None,
        clock: Callable[[], float] = time.monotonic,
        sleep: Callable[[float], None] = time.sleep,
    ) -> None:
        """Open the run file ``path`` for replay."""
        if block_samples < 1:
            raise InputError(f"replay block size {block_samples!r} samples must be >= 1")
        if speed is not None and not speed > 0.0:
            raise InputError(f"replay speed {speed!r} must be > 0 (or None: as fast as possible)")
        self._reader = RunReader(path)
        self.name = f"replay of {path}"
        self.block_samples = block_samples
        self.speed = speed
        self._clock, self._sleep = clock, sleep
        self._next: int | None = None  # index of the next block's first sample, None: stopped
        self._started_at = 0.0

    @property
    def channels(self) -> tuple[Channel, ...]:
        """The stored channels and their calibration, in column order."""
        return self._reader.channels

    @property
    def rate(self) -> float:
        """The stored sample rate, Hz."""
        return self._reader.rate

    @property
    def reader(self) -> RunReader:
        """The open run file (metadata, events, results of the replayed run)."""
        return self._reader

    @reads
    def start(self) -> None:
        """Start replaying from the first stored sample, which becomes sample index 0."""
        self._next = 0
        self._started_at = self._clock()

    @reads
    def read_block(self, timeout: float | None = None) -> Block:
        """The next block.

        In real time, waits until the block's last sample is due; raises InstrumentTimeout
        when that is more than ``timeout`` s away (after waiting ``timeout``). Raises
        EndOfReplay after the last block and InterlockError before :meth:`start`.
        """
        if self._next is None:
            raise InterlockError(
                self.name, "read_block", "the replay is not started", "call start() first"
            )
        first = self._next
        stored = self._reader.n_samples
        if first >= stored:
            raise EndOfReplay(
                self.name,
                "read_block",
                f"all {stored} samples have been replayed",
                "stop the acquisition; start() replays the run again from its beginning",
            )
        stop = min(first + self.block_samples, stored)
        if self.speed is not None:
            self._wait_until(self._started_at + stop / self.rate / self.speed, timeout)
        offset = self._reader.start_index
        block = self._reader.samples_at(offset + first, offset + stop)
        self._next = stop
        return Block(first, block.rate, block.channels, block.units, block.data)

    @removes_energy
    def stop(self) -> None:
        """Stop replaying."""
        self._next = None

    @removes_energy
    def safe_state(self) -> None:
        """Stopped is the DAQ's safe state."""
        self.stop()

    @removes_energy
    def close(self) -> None:
        """Stop and close the run file."""
        self.stop()
        self._reader.close()

    def _wait_until(self, due: float, timeout: float | None) -> None:
        wait = due - self._clock()
        if wait <= 0.0:
            return
        if timeout is not None and wait > timeout:
            self._sleep(timeout)
            raise InstrumentTimeout(
                self.name,
                "read_block",
                f"the next block is due in {wait:.3g} s, after the timeout of {timeout:g} s",
                "read with a longer timeout, smaller blocks or a higher replay speed",
            )
        self._sleep(wait)
