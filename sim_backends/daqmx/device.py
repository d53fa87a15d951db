"""The simulated NI card: analog inputs wired to the world's channels, an output to the shaker.

:class:`SimulatedDevice` is the hardware under the simulated driver: it knows its physical
channels, acquires the world's samples into an input buffer of the task's size, clips
each input at its range, and plays the analog output on the world's shaker. Besides the
wired inputs it has the two internal channels of NI's M and X Series devices that a
program can read without wiring: ``Dev1/_ao0_vs_aognd`` (the analog output, measured
inside the card) and ``Dev1/_aignd_vs_aignd`` (0 V).

How its clock moves depends on who advances the world:

- **on read** (the simulated rig, ``runner_fed=False``): the world advances only as far as
  a read needs. On a real-time world (``RealTimeClock``) the card has acquired what wall
  time (times ``speed``) has reached since the start, and a reader that falls more than
  the buffer behind loses samples (-200279 at its next read); a read whose samples do
  not come within its timeout gets what came and -200284. On a virtual-time world the
  card acquires only up to the :class:`Horizon` the rig allows, deterministically.
- **fed by a runner** (a served world, ``labgyro sim run``, ``runner_fed=True``): a thread
  advances the world with wall time and hands every advance to :meth:`record`, which
  fills the running acquisition's buffer as a card's DMA does; reads wait for it.

Faults are out of band: :meth:`inject_overflow`, :meth:`hold_reader`, :meth:`saturate_probes`.
"""

import math
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from nidaqmx.error_codes import DAQmxErrors

from drivers.interfaces import ShakerMode, ShakerState
from sim_backends.daqmx.errors import DeviceError
from sim_backends.world import RealTimeClock, Samples, World

#: Longest single wait of a blocked read before it looks again, s of wall time.
POLL_S = 0.05
#: The internal channels (after the device name) and what they measure.
AO_LOOPBACK, GROUND = "_ao0_vs_aognd", "_aignd_vs_aignd"


class Horizon:
    """How far a virtual-time world may be acquired: a world sample index, or unlimited.

    Unlimited until a paced acquisition closes it (:meth:`close_at`, a run starts); the
    rig raises it as the protocol waits (:meth:`allow`) and opens it as the run's
    acquisition stops. A read waits while its first sample is beyond the limit.
    """

    def __init__(self) -> None:
        self._limit: int | None = None
        self._released = False
        self._changed = threading.Condition()

    @property
    def limit(self) -> int | None:
        """The world sample index acquisition may reach, or None (unlimited)."""
        return self._limit

    def allow(self, index: int) -> None:
        """Let acquisition run up to world sample ``index`` (never lowers the limit)."""
        with self._changed:
            if self._limit is not None and index > self._limit:
                self._limit = index
                self._changed.notify_all()

    def open(self) -> None:
        """No limit, at the pace of a real card: the end of a run, so that a waiting read
        returns and its reader can stop, reading no more than a block meanwhile."""
        with self._changed:
            self._limit, self._released = None, True
            self._changed.notify_all()

    def close_at(self, index: int) -> None:
        """Limit acquisition to ``index`` from now (a paced acquisition starts)."""
        with self._changed:
            self._limit, self._released = index, False

    def wait(self, index: int, cancelled: Callable[[], bool]) -> bool:
        """Wait until ``index`` is allowed; False when ``cancelled()`` became true first."""
        with self._changed:
            while self._limit is not None and self._limit < index:
                if cancelled():
                    return False
                self._changed.wait(POLL_S)
            released = self._released
        if released:
            time.sleep(POLL_S)
        return True


def default_input_buffer(rate: float) -> int:
    """DAQmx's input buffer per channel for a continuous acquisition at ``rate`` Hz, samples.

    NI's table ("How Is Buffer Size Determined?"): up to 100 S/s 1 kS, up to 10 kS/s
    10 kS, up to 1 MS/s 100 kS, above 1 MS. The buffer is the larger of this and the
    timing's samples per channel, unless the program sets ``in_stream.input_buf_size``.
    """
    if rate <= 100.0:
        return 1_000
    if rate <= 10_000.0:
        return 10_000
    return 100_000 if rate <= 1_000_000.0 else 1_000_000


@dataclass
class OutputProgram:
    """What the analog output plays: ``volts`` from world time ``since`` s at ``rate`` Hz,
    repeated (regeneration) or once (``finite``) and then its last value held."""

    volts: np.ndarray
    rate: float
    since: float
    finite: bool

    @property
    def end(self) -> float:
        """World time a finite output ends, s (infinite when regenerated)."""
        return self.since + self.volts.size / self.rate if self.finite else math.inf

    def value_at(self, times: np.ndarray) -> np.ndarray:
        """The output at world ``times`` s, V."""
        index = np.floor((times - self.since) * self.rate + 1e-9).astype(np.int64)
        if self.finite:
            return self.volts[np.clip(index, 0, self.volts.size - 1)]
        return self.volts[np.maximum(index, 0) % self.volts.size]


class Acquisition:
    """One running analog-input acquisition: its inputs, its buffer and how far it was read.

    ``columns``: the card's inputs read, in the task's order; ``low``, ``high``: each one's
    range (V); ``start``: the world sample index of its first sample; ``total``: samples
    per channel of a finite acquisition (None: continuous); ``size``: the buffer, samples
    per channel; ``step``: world samples per acquired sample (the rate's divisor).
    """

    def __init__(
        self,
        columns: list[int],
        low: np.ndarray,
        high: np.ndarray,
        *,
        start: int,
        total: int | None,
        size: int,
        step: int = 1,
    ) -> None:
        self.columns, self.low, self.high = columns, low, high
        self.start, self.total, self.size, self.step = start, total, size, step
        self.read = 0
        self.written = 0
        self.lost = False
        self.stopped = False
        self.ring: np.ndarray | None = None

    def remaining(self) -> int | None:
        """Samples per channel still to be read of a finite acquisition (None: continuous)."""
        return None if self.total is None else self.total - self.read


class SimulatedDevice:
    """The card: ``ai_wiring`` maps each physical input (``Dev1/ai0``) to a world channel.

    ``ao_channel``: the output wired to the shaker's amplifier. ``horizon``: on a
    virtual-time world read on demand, how far the rig lets acquisition run. ``lock``:
    held while the world advances or its shaker changes (a served rig's lock).
    ``terminal_configurations``: the ``TerminalConfiguration`` names its inputs take (the
    first is what DEFAULT means). ``max_input_range``: its largest input range, +-V.
    ``runner_fed``: a runner advances the world and calls :meth:`record` (see above).
    """

    def __init__(
        self,
        world: World,
        ai_wiring: dict[str, str],
        *,
        ao_channel: str = "Dev1/ao0",
        horizon: Horizon | None = None,
        lock: Any = None,
        terminal_configurations: tuple[str, ...] = ("DIFF", "RSE", "NRSE", "PSEUDO_DIFF"),
        max_input_range: float = 10.0,
        runner_fed: bool = False,
    ) -> None:
        self.world, self.horizon, self.runner_fed = world, horizon, runner_fed
        self.terminal_configurations = terminal_configurations
        self.max_input_range = max_input_range
        self.lock = lock if lock is not None else threading.RLock()
        self.ao_channel = ao_channel
        self.names = sorted({physical.split("/")[0] for physical in (*ai_wiring, ao_channel)})
        world_columns = len(world.channels)
        self.inputs = {p: world.channels.index(name) for p, name in ai_wiring.items()}
        device = ao_channel.split("/")[0]
        self.inputs[f"{device}/{AO_LOOPBACK}"] = world_columns
        self.inputs[f"{device}/{GROUND}"] = world_columns + 1
        self._probes = [world.channels.index(name) for name in world.probes.names]
        self.overflows = 0
        self.samples_acquired = 0
        self.probe_shift = 0.0
        self._inject_overflow = False
        self._hold_reader_s = 0.0
        self._reserved: dict[str, str] = {}
        self._input: Acquisition | None = None
        self._output: OutputProgram | None = None
        self._latest: np.ndarray | None = None
        self._arrived = threading.Condition(self.lock)

    # -- names ---------------------------------------------------------------------------------

    def physical_inputs(self, device: str) -> list[str]:
        """The analog inputs of ``device``: the wired ones, then the internal ones."""
        return [p for p in self.inputs if p.split("/")[0] == device]

    def physical_outputs(self, device: str) -> list[str]:
        """The analog outputs of ``device``."""
        return [self.ao_channel] if self.ao_channel.split("/")[0] == device else []

    def check_device(self, name: str) -> None:
        """-200220 unless ``name`` is one of the card's device names."""
        if name not in self.names:
            raise DeviceError(
                DAQmxErrors.INVALID_DEVICE_ID,
                f"Device identifier is invalid: {name!r} (devices: {', '.join(self.names)})",
            )

    def input_column(self, physical: str) -> int:
        """The card's column of input ``physical``; -200220 / -200170 when there is none."""
        self.check_device(physical.split("/")[0])
        if physical not in self.inputs:
            raise DeviceError(
                DAQmxErrors.PHYSICAL_CHAN_DOES_NOT_EXIST,
                f"Physical channel specified does not exist on this device: {physical!r} "
                f"(analog inputs: {', '.join(self.inputs)})",
            )
        return self.inputs[physical]

    def check_output(self, physical: str) -> None:
        """-200220 / -200170 unless ``physical`` is the output wired to the shaker."""
        self.check_device(physical.split("/")[0])
        if physical != self.ao_channel:
            raise DeviceError(
                DAQmxErrors.PHYSICAL_CHAN_DOES_NOT_EXIST,
                f"Physical channel specified does not exist on this device: {physical!r} "
                f"(analog outputs: {self.ao_channel})",
            )

    def reserve(self, kind: str, owner: str) -> None:
        """Reserve the card's analog input or output (``kind`` "ai" or "ao") for ``owner``."""
        holder = self._reserved.get(kind)
        if holder is not None and holder != owner:
            raise DeviceError(
                DAQmxErrors.PAL_RESOURCE_RESERVED,
                f"The specified resource is reserved: the device's analog "
                f"{'input' if kind == 'ai' else 'output'} is in use by task {holder!r}",
            )
        self._reserved[kind] = owner

    def release(self, kind: str, owner: str) -> None:
        """Release what ``owner`` reserved."""
        if self._reserved.get(kind) == owner:
            del self._reserved[kind]

    # -- faults (out of band) ------------------------------------------------------------------

    def inject_overflow(self) -> None:
        """The next read finds the buffer overflowed (-200279), as after a stalled reader."""
        self._inject_overflow = True

    def hold_reader(self, seconds: float) -> None:
        """The next read first waits ``seconds`` of wall time: a reader that falls behind."""
        self._hold_reader_s = float(seconds)

    def saturate_probes(self, shift: float | None) -> None:
        """Add ``shift`` V to every probe's voltage (the gap drifts); None: no shift."""
        self.probe_shift = 0.0 if shift is None else float(shift)

    def clear(self) -> None:
        """End every fault."""
        self._inject_overflow, self._hold_reader_s, self.probe_shift = False, 0.0, 0.0

    # -- analog input ----------------------------------------------------------------------------

    def start_input(self, acquisition: Acquisition) -> Acquisition:
        """Start ``acquisition`` at the world's next sample (its buffer empty)."""
        with self.lock:
            acquisition.start = self.world.sample_index
            if self.runner_fed:
                acquisition.ring = np.empty((acquisition.size, len(acquisition.columns)))
            elif isinstance(self.world.clock, RealTimeClock):
                self.world.clock.anchor(self.world.time)
            self._input = acquisition
        return acquisition

    def stop_input(self, acquisition: Acquisition) -> None:
        """Stop ``acquisition``: its buffer is gone, a waiting read returns."""
        with self._arrived:
            acquisition.stopped = True
            if self._input is acquisition:
                self._input = None
            self._arrived.notify_all()

    def acquired(self, acquisition: Acquisition) -> int:
        """Samples per channel the card has acquired into ``acquisition``'s buffer so far.

        On a virtual-time world read on demand, as many as the horizon allows, at most a
        full buffer beyond what was read (the card is as fast as its reader).
        """
        if self.runner_fed:
            count = acquisition.written
        elif isinstance(self.world.clock, RealTimeClock):
            rate = self.world.settings.sample_rate
            count = math.floor(self.world.clock.world_time_now() * rate + 1e-9) - acquisition.start
        else:
            count = acquisition.read + acquisition.size
            limit = None if self.horizon is None else self.horizon.limit
            if limit is not None:
                count = min(count, limit - acquisition.start)
        count = max(count, acquisition.read)
        return count if acquisition.total is None else min(count, acquisition.total)

    def fetch(
        self, acquisition: Acquisition, count: int, timeout: float
    ) -> tuple[np.ndarray, DeviceError | None]:
        """The next ``count`` samples (samples x inputs, V, clipped), or those that came in
        ``timeout`` s of wall time (negative: no limit) and the error that ended the wait."""
        if self._hold_reader_s:
            hold, self._hold_reader_s = self._hold_reader_s, 0.0
            time.sleep(hold)
        if self._inject_overflow:
            self._inject_overflow = False
            if not self.runner_fed:  # the samples were acquired, and overwritten
                with self.lock:
                    self.world.advance_samples(count)
                self.samples_acquired += count
            self._lose(acquisition)
        if acquisition.lost:
            raise self._loss(acquisition)
        if self.runner_fed:
            return self._fetch_recorded(acquisition, count, timeout)
        return self._fetch_on_read(acquisition, count, timeout)

    def sample_now(self, columns: list[int], low: np.ndarray, high: np.ndarray) -> np.ndarray:
        """One sample of ``columns`` now (an on-demand read), V, clipped: 1 x inputs."""
        with self._arrived:
            if not self.runner_fed:
                return self._card_volts(self._advance(1), columns, low, high)
            while self._latest is None:
                self._arrived.wait(POLL_S)
            latest = self._latest
        return self._inputs_of(latest[None, :], self.world.sample_index - 1, columns, low, high)

    def wait_acquired(self, acquisition: Acquisition, count: int, deadline: float) -> bool:
        """Wait until ``count`` samples per channel are acquired or stopped; False at the
        wall-time ``deadline`` (``time.monotonic``) first."""
        with self._arrived:
            while self.acquired(acquisition) < count and not acquisition.stopped:
                left = deadline - time.monotonic()
                if left <= 0.0:
                    return False
                self._arrived.wait(min(left, POLL_S))
        return True

    def record(self, samples: Samples) -> None:
        """A runner advanced the world: fill the running acquisition's buffer (lock held)."""
        with self._arrived:
            self._end_finite_output()
            n = samples.volts.shape[0]
            if n:
                self._latest = samples.volts[-1].copy()
            acquisition = self._input
            if n and acquisition is not None and not (acquisition.lost or acquisition.stopped):
                self._fill(acquisition, samples)
            self._arrived.notify_all()

    def _fill(self, acquisition: Acquisition, samples: Samples) -> None:
        offset = samples.start_index - acquisition.start
        indices = np.arange(samples.volts.shape[0])
        keep = indices[(offset + indices >= 0) & ((offset + indices) % acquisition.step == 0)]
        if acquisition.total is not None:
            keep = keep[: max(acquisition.total - acquisition.written, 0)]
        if not keep.size:
            return
        rows = self._inputs_of(
            samples.volts[keep], samples.start_index + int(keep[0]), acquisition.columns,
            acquisition.low, acquisition.high, acquisition.step,
        )  # fmt: skip
        ring, size = acquisition.ring, acquisition.size
        if acquisition.written + len(rows) - acquisition.read > size:
            self._lose(acquisition, raise_it=False)
            return
        slots = (acquisition.written + np.arange(len(rows))) % size
        ring[slots] = rows
        acquisition.written += len(rows)
        self.samples_acquired += len(rows)

    def _fetch_recorded(
        self, acquisition: Acquisition, count: int, timeout: float
    ) -> tuple[np.ndarray, DeviceError | None]:
        deadline = math.inf if timeout < 0 else time.monotonic() + timeout
        error = None
        with self._arrived:
            while acquisition.written - acquisition.read < count:
                if acquisition.lost:
                    raise self._loss(acquisition)
                left = deadline - time.monotonic()
                if acquisition.stopped:  # what DAQmx returns here is [unknown]
                    error = DeviceError(
                        DAQmxErrors.SAMPLES_NOT_YET_AVAILABLE,
                        "the task was stopped while this read waited for its samples",
                    )
                    break
                if left <= 0.0:
                    error = self._timeout(timeout)
                    break
                self._arrived.wait(min(left, POLL_S))
            got = min(count, acquisition.written - acquisition.read)
            slots = (acquisition.read + np.arange(got)) % acquisition.size
            rows = acquisition.ring[slots].copy()
            acquisition.read += got
        return rows, error

    def _fetch_on_read(
        self, acquisition: Acquisition, count: int, timeout: float
    ) -> tuple[np.ndarray, DeviceError | None]:
        clock, error, got = self.world.clock, None, count
        if isinstance(clock, RealTimeClock):
            got, error = self._wait_in_real_time(acquisition, clock, count, timeout)
        elif self.horizon is not None and not self.horizon.wait(
            self.world.sample_index + 1, lambda: acquisition.stopped
        ):
            raise DeviceError(DAQmxErrors.SAMPLES_NOT_YET_AVAILABLE, "the task was stopped")
        computing = time.monotonic()
        with self.lock:
            samples = self._advance(got)
        if isinstance(clock, RealTimeClock):  # a slow simulation holds the clock back
            excess = (
                time.monotonic() - computing - got / self.world.settings.sample_rate / clock.speed
            )
            if excess > 0.0:
                clock.delay(excess)
        acquisition.read += got
        return self._card_volts(
            samples, acquisition.columns, acquisition.low, acquisition.high
        ), error

    def _wait_in_real_time(
        self, acquisition: Acquisition, clock: RealTimeClock, count: int, timeout: float
    ) -> tuple[int, DeviceError | None]:
        rate = self.world.settings.sample_rate
        end = self.world.sample_index + count
        deadline = math.inf if timeout < 0 else time.monotonic() + timeout
        while True:
            acquired = math.floor(clock.world_time_now() * rate + 1e-9)
            if acquired - self.world.sample_index > acquisition.size:
                self._lose(acquisition)
            if acquired >= end or acquisition.stopped:
                return count, None
            wait = (end - acquired) / rate / clock.speed
            if time.monotonic() + wait > deadline:
                time.sleep(max(0.0, deadline - time.monotonic()))
                acquired = math.floor(clock.world_time_now() * rate + 1e-9)
                ready = min(max(acquired - self.world.sample_index, 0), count)
                return ready, self._timeout(timeout)
            time.sleep(min(wait, POLL_S))

    def _advance(self, count: int) -> Samples:
        """The world's next ``count`` samples (lock held); a finite output ends on time."""
        self._end_finite_output()
        samples = self.world.advance_samples(count)
        self.samples_acquired += count
        return samples

    def _card_volts(
        self, samples: Samples, columns: list[int], low: np.ndarray, high: np.ndarray
    ) -> np.ndarray:
        return self._inputs_of(samples.volts, samples.start_index, columns, low, high)

    def _inputs_of(
        self,
        volts: np.ndarray,
        first: int,
        columns: list[int],
        low: np.ndarray,
        high: np.ndarray,
        step: int = 1,
    ) -> np.ndarray:
        """The card's inputs ``columns`` for world samples ``volts`` (rows ``first``,
        ``first + step``, ...): the world's channels, the probe shift, the internal
        channels, clipped at each input's range."""
        world_columns = volts.shape[1]
        if max(columns) < world_columns and not self.probe_shift:
            return np.clip(volts[:, columns], low, high)
        rows = np.empty((volts.shape[0], len(columns)))
        for j, column in enumerate(columns):
            if column < world_columns:
                rows[:, j] = volts[:, column]
                if column in self._probes:
                    rows[:, j] += self.probe_shift
            elif column == world_columns and self._output is not None:
                times = (first + step * np.arange(volts.shape[0])) / self.world.settings.sample_rate
                rows[:, j] = self._output.value_at(times)
            else:
                rows[:, j] = 0.0
        return np.clip(rows, low, high)

    def _lose(self, acquisition: Acquisition, *, raise_it: bool = True) -> None:
        if not acquisition.lost:
            self.overflows += 1
        acquisition.lost = True
        if raise_it:
            raise self._loss(acquisition)

    @staticmethod
    def _loss(acquisition: Acquisition) -> DeviceError:
        return DeviceError(
            DAQmxErrors.SAMPLES_NO_LONGER_AVAILABLE,
            "The application is not able to keep up with the hardware acquisition. "
            "Attempted to read samples that are no longer available (buffer of "
            f"{acquisition.size} samples per channel). Increasing the buffer size, reading "
            "the data more frequently, or specifying a fixed number of samples to read "
            "instead of reading all available samples might correct the problem.",
        )

    @staticmethod
    def _timeout(timeout: float) -> DeviceError:
        return DeviceError(
            DAQmxErrors.SAMPLES_NOT_YET_AVAILABLE,
            f"Some or all of the samples requested have not yet been acquired (timeout "
            f"{timeout:g} s). To wait for the samples to become available use a longer read "
            "timeout or read later in your program.",
        )

    # -- analog output -----------------------------------------------------------------------------

    def start_output(self, volts: np.ndarray, rate: float, *, finite: bool = False) -> None:
        """The shaker's amplifier gets ``volts`` at ``rate`` Hz from now, repeated or once
        (``finite``), then held; one value is held at once."""
        with self.lock:
            self._output = OutputProgram(volts, rate, self.world.time, finite and volts.size > 1)
            self._play(volts, rate)

    def hold_output(self) -> None:
        """A stopped output holds the value it was at."""
        with self.lock:
            program = self._output
            if program is None:
                return
            value = program.value_at(np.array([self.world.time]))
            self._output = OutputProgram(value, 1.0, self.world.time, False)
            self._play(value, 1.0)

    def output_done(self) -> bool:
        """A finite output has played its last sample."""
        with self.lock:
            self._end_finite_output()
            program = self._output
            return program is None or not program.finite

    def output_generated(self) -> int:
        """Samples the output has played since it started (a regenerated one keeps counting)."""
        with self.lock:
            program = self._output
            if program is None:
                return 0
            played = math.floor((self.world.time - program.since) * program.rate + 1e-9)
            return min(played, program.volts.size) if program.finite else played

    def _end_finite_output(self) -> None:
        program = self._output
        if program is not None and program.finite and self.world.time >= program.end:
            last = program.volts[-1:]
            self._output = OutputProgram(last, 1.0, program.end, False)
            self._play(last, 1.0)

    def _play(self, volts: np.ndarray, rate: float) -> None:
        rms = float(np.sqrt(np.mean(volts**2)))
        peak = float(np.max(np.abs(volts)))
        state = (
            ShakerState(ShakerMode.WHITE_NOISE, rms)
            if volts.size > 1
            else ShakerState(ShakerMode.SINE if peak else ShakerMode.OFF, peak)
        )
        self.world.shaker.play(volts, rate, state)
