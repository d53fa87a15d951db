"""The acquisition pump: the only reader of the DAQ, from its start to its stop.

One thread reads every block as the DAQ delivers it and hands it, in order, to the
subscribers: the run writer (which queues within a memory budget and never blocks),
the input-range watch, the live view and the progress bar. The pump waits for nobody:
not the protocol, a prompt, a pause, a dialog or a slow figure. Whoever needs samples
waits for a sample index the pump reports (:meth:`Acquisition.wait_until`).

On hardware and on a simulated rig paced in real time the pump reads continuously
("free-running"). On virtual time (the simulated rig as fast as possible, a computed or
replayed source) there is nothing to keep up with: the pump reads only as far as
someone waits, and ``demand(index)`` tells the rig's clock how far the world may go, so
a ten-minute experiment still takes milliseconds and stays deterministic; and it waits
for a subscriber that falls behind (``throttle``: the run writer's disk) rather than
pile up blocks for it, since no sample is lost by waiting there.

A subscriber's failure (the writer's disk, its memory budget) or the DAQ's (overflow,
timeout) stops the pump; the failure is raised to every waiter and by :meth:`check`, and
one that comes while the pump is being stopped is raised by :meth:`stop`. :meth:`stop`
waits at most :data:`STOP_TIMEOUT_S` for the pump, then says what it waited for.
"""

import threading
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from drivers.interfaces import DAQ, Block, DataLossError, InstrumentTimeout

#: Longest wait of a waiter before it looks at its own conditions again (abort, pause), s.
POLL_S = 0.05
#: Longest wait for the pump's thread to end once asked to stop, s of wall time.
STOP_TIMEOUT_S = 10.0

Subscriber = Callable[[Block], None]


@dataclass(frozen=True)
class AcquisitionStats:
    """What the pump saw: samples per channel, blocks, rate (Hz), gaps and overflows."""

    samples: int
    blocks: int
    rate_hz: float
    gaps: int
    overflows: int

    def as_json(self) -> dict[str, float | int]:
        """The ``acquisition`` block of ``labgyro run --json``."""
        return {
            "samples": self.samples,
            "rate_hz": self.rate_hz,
            "gaps": self.gaps,
            "overflows": self.overflows,
        }


class Acquisition:
    """Owns ``daq`` while it runs; see the module docstring.

    ``demand``: on virtual time, called with the run's sample index up to which samples
    are waited for (None: free-running). ``release``: called before the DAQ stops, so
    that a reader waiting on virtual time returns. ``throttle``: on virtual time, called
    before each read with a timeout (s); it returns whether the pump may read now (False:
    it asks again), so that a slow subscriber is waited for. A free-running pump never
    calls it.
    """

    def __init__(
        self,
        daq: DAQ,
        *,
        demand: Callable[[int], None] | None = None,
        release: Callable[[], None] | None = None,
        throttle: Callable[[float], bool] | None = None,
    ) -> None:
        self.daq = daq
        self._demand_hook, self._release = demand, release
        self._throttle = throttle if demand is not None else None
        self._subscribers: list[Subscriber] = []
        self._changed = threading.Condition()
        self._demanded = 0
        self._next_index = 0
        self._blocks = 0
        self._gaps = 0
        self._overflows = 0
        self._failure: BaseException | None = None
        self._stopping = False
        self._thread: threading.Thread | None = None
        self._handing = threading.Lock()  # held while a block goes to the subscribers
        self._stop_failure: BaseException | None = None

    @property
    def free_running(self) -> bool:
        """Whether the pump reads continuously (hardware, real time)."""
        return self._demand_hook is None

    @property
    def rate(self) -> float:
        """Sample rate, Hz."""
        return self.daq.rate

    @property
    def next_index(self) -> int:
        """Index of the first sample not yet handed to the subscribers."""
        return self._next_index

    @property
    def failure(self) -> BaseException | None:
        """What stopped the pump early, or None."""
        return self._failure

    @property
    def stats(self) -> AcquisitionStats:
        """Samples, blocks, gaps and overflows so far."""
        return AcquisitionStats(
            self._next_index, self._blocks, self.daq.rate, self._gaps, self._overflows
        )

    def subscribe(self, subscriber: Subscriber) -> int:
        """Hand every block to ``subscriber`` on the pump's thread; it must not block.

        Returns the index of the first sample it will see: no block is handed on between
        the subscription and that index.
        """
        with self._handing:
            self._subscribers.append(subscriber)
            return self._next_index

    def start(self) -> None:
        """Start the DAQ and the pump (index 0 is the DAQ's first sample)."""
        self.daq.start()
        self._thread = threading.Thread(target=self._pump, name="labgyro acquisition", daemon=True)
        self._thread.start()

    def wait_until(self, index: int, check: Callable[[], None] = lambda: None) -> None:
        """Return once samples [0, ``index``) are handed on; ``check()`` runs between looks.

        Raises the pump's failure, or whatever ``check`` raises (an abort, a pause).
        """
        self.demand(index)
        with self._changed:
            while self._next_index < index:
                self._raise_failure()
                self._changed.release()
                try:
                    check()
                finally:
                    self._changed.acquire()
                if self._next_index < index and self._failure is None:
                    self._changed.wait(POLL_S)

    def demand(self, index: int) -> None:
        """On virtual time, let the pump read up to sample ``index``; free-running: nothing."""
        if self._demand_hook is None:
            return
        with self._changed:
            if index <= self._demanded:
                return
            self._demanded = index
            self._changed.notify_all()
        self._demand_hook(index)

    def check(self) -> None:
        """Raise the pump's failure, if any."""
        with self._changed:
            self._raise_failure()

    def collect(self, samples: int) -> tuple[int, Callable[[], np.ndarray]]:
        """Keep the next ``samples`` samples as they pass: (their first index, the call that
        gives them, stacked).

        The keeper subscribes before the first index is taken, so no block passes unseen;
        the call raises DataLossError, naming the gap, when fewer samples were kept.
        """
        kept: list[np.ndarray] = []
        channels = len(self.daq.channels)
        window = [0, 0]

        def keep(block: Block) -> None:
            lo, hi = max(block.start_index, window[0]), min(block.next_index, window[1])
            if hi > lo:
                kept.append(block.data[lo - block.start_index : hi - block.start_index].copy())

        with self._handing:
            self._subscribers.append(keep)
            window[:] = [self._next_index, self._next_index + samples]
        start, stop = window

        def collected() -> np.ndarray:
            self._subscribers.remove(keep)
            data = np.vstack(kept) if kept else np.zeros((0, channels))
            if data.shape[0] != samples:
                raise DataLossError(
                    getattr(self.daq, "name", "DAQ"),
                    "collect",
                    f"kept {data.shape[0]} of the samples [{start}, {stop}) asked for: "
                    f"samples {start + data.shape[0]} to {stop} are missing",
                    "run the step again; if it repeats, the acquisition stopped early",
                )
            return data

        return start, collected

    def stop(self) -> None:
        """Stop the pump, then the DAQ (even when the pump failed); raises the DAQ's error."""
        with self._changed:
            self._stopping = True
            self._changed.notify_all()
        if self._release is not None:
            self._release()
        thread, self._thread = self._thread, None
        if thread is not None:
            thread.join(STOP_TIMEOUT_S)
        self.daq.stop()
        if thread is not None and thread.is_alive():
            raise InstrumentTimeout(
                getattr(self.daq, "name", "DAQ"),
                "read_block",
                f"the acquisition's thread did not stop within {STOP_TIMEOUT_S:g} s: it is "
                "still waiting for a block from the DAQ (stopping the DAQ did not end that "
                "wait either)",
                "check the DAQ's device and driver; the samples handed on so far are kept",
            )
        with self._changed:
            failure, self._stop_failure = self._stop_failure, None
        if failure is not None:
            raise failure

    def _pump(self) -> None:
        try:
            while True:
                with self._changed:
                    while not self._stopping and not self._wanted():
                        self._changed.wait()
                    if self._stopping:
                        return
                if self._throttle is not None and not self._throttle(POLL_S):
                    continue  # a subscriber is behind; look at stop and demand again
                try:
                    block = self.daq.read_block()
                except DataLossError:
                    self._overflows += 1
                    raise
                self._hand_on(block)
        except BaseException as failure:  # raised to every waiter, or by stop; never lost
            with self._changed:
                if self._stopping:
                    self._stop_failure = failure
                else:
                    self._failure = failure
                self._changed.notify_all()

    def _wanted(self) -> bool:
        return self._demand_hook is None or self._next_index < self._demanded

    def _hand_on(self, block: Block) -> None:
        if block.start_index != self._next_index:
            self._gaps += 1
            raise DataLossError(
                getattr(self.daq, "name", "DAQ"),
                "read_block",
                f"block starts at sample {block.start_index}, expected {self._next_index}",
                "start a new acquisition; the record has a gap",
            )
        with self._handing:
            for subscriber in tuple(self._subscribers):
                subscriber(block)
            with self._changed:
                self._next_index = block.next_index
                self._blocks += 1
                self._changed.notify_all()

    def _raise_failure(self) -> None:
        if self._failure is not None:
            raise self._failure
