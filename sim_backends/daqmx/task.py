"""A DAQmx task on the simulated card: channels, timing, its state, reads, writes, events.

:class:`SimTask` follows NI-DAQmx's task state model as the C API exposes it (the
interpreter maps each C call onto one method here):

- a task holds analog-input or analog-output voltage channels, never both (-200559);
  ``Dev1/ai0:2`` makes three channels, named ``name0``, ``name1``, ... when a name is given;
- ``cfg_samp_clk_timing`` sets a finite or continuous sample clock; a finite acquisition
  ends after its samples per channel, a read past its end is -200278; a continuous one
  has the larger of its samples per channel and DAQmx's default for its rate as buffer;
- a read of a task that is not running starts it (``in_stream.auto_start``, True by
  default) and stops it again after the read, or, finite, after its last sample, as
  NI's "Using the Start Task function" describes; on-demand (no timing) a read returns
  the present value (N times for N samples: a software-timed burst is one instant here);
- an every-N-samples event calls back on a thread of its own, as DAQmx's do, and a done
  event when a finite task has acquired or generated its last sample.
"""

import math
import sys
import threading
import time
import traceback
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from nidaqmx.constants import AcquisitionType, Edge, FillMode, TerminalConfiguration
from nidaqmx.error_codes import DAQmxErrors
from nidaqmx.utils import unflatten_channel_string

from sim_backends.daqmx.device import Acquisition, SimulatedDevice, default_input_buffer
from sim_backends.daqmx.errors import DeviceError, not_modelled

#: A pause of a loop that waits for the card, s of wall time.
POLL_S = 0.01
#: DAQmx's "wait forever" timeout.
WAIT_INFINITELY = -1.0


@dataclass
class Channel:
    """A virtual channel: its name, physical channel, range (V) and, for an input, the card's
    column and terminal configuration (a ``TerminalConfiguration`` value)."""

    name: str
    physical: str
    low: float
    high: float
    column: int = -1
    terminal: int = TerminalConfiguration.DEFAULT.value
    description: str = ""


@dataclass
class Timing:
    """The sample clock: rate (Hz), finite or continuous, samples per channel."""

    rate: float
    mode: AcquisitionType
    samples: int
    edge: Edge = Edge.RISING


def expand(physical: str, name: str) -> list[tuple[str, str]]:
    """``(physical, virtual name)`` of each channel ``physical`` names (``Dev1/ai0:2``)."""
    physicals = unflatten_channel_string(physical)
    if not physicals:
        raise DeviceError(DAQmxErrors.PHYSICAL_CHAN_DOES_NOT_EXIST, "no physical channel given")
    names = unflatten_channel_string(name) if name else []
    if name and len(names) == 1 and len(physicals) > 1:
        names = [f"{name}{index}" for index in range(len(physicals))]
    if names and len(names) != len(physicals):
        raise DeviceError(
            DAQmxErrors.INVALID_ATTRIBUTE_VALUE,
            f"{len(names)} channel names for {len(physicals)} physical channels",
        )
    return list(zip(physicals, names or physicals, strict=True))


class SimTask:
    """One task on ``device``: ``handle`` and ``name`` as DAQmx knows it."""

    def __init__(self, handle: int, name: str, device: SimulatedDevice) -> None:
        self.handle, self.name, self.device = handle, name, device
        self.inputs: list[Channel] = []
        self.outputs: list[Channel] = []
        self.timing: Timing | None = None
        self.input_buffer: int | None = None
        self.output_buffer: int | None = None
        self.auto_start = True
        self.read_all_available = False
        self.channels_to_read: list[str] = []
        self.running = False
        self.started_by_read = False
        self.acquisition: Acquisition | None = None
        self.output: np.ndarray | None = None  # channels x samples, V
        self.generated_from = 0
        self.every_n: tuple[int, Callable[..., Any], Any] | None = None
        self.on_done: tuple[Callable[..., Any], Any] | None = None
        self._events: _EventThread | None = None
        self.last_created: list[str] = []

    # -- channels --------------------------------------------------------------------------------

    @property
    def channels(self) -> list[Channel]:
        """Every virtual channel, in the order they were added."""
        return self.inputs or self.outputs

    def add_input(self, physical: str, name: str, terminal: int, low: float, high: float) -> None:
        """Voltage inputs on ``physical`` (a list or range), read in [low, high] V."""
        self._check_can_add(self.outputs, "analog input")
        device = self.device
        configuration = TerminalConfiguration(terminal).name
        if configuration != "DEFAULT" and configuration not in device.terminal_configurations:
            raise DeviceError(
                DAQmxErrors.INVALID_ATTRIBUTE_VALUE,
                f"{physical}: terminal configuration {configuration} is not supported by the "
                f"device (supported: {', '.join(device.terminal_configurations)})",
            )
        if configuration == "DEFAULT":
            terminal = TerminalConfiguration[device.terminal_configurations[0]].value
        added = [
            Channel(virtual, p, *self._input_range(p, low, high), device.input_column(p), terminal)
            for p, virtual in expand(physical, name)
        ]
        self._append(self.inputs, added)

    def add_output(self, physical: str, name: str, low: float, high: float) -> None:
        """Voltage outputs on ``physical``, written in [low, high] V."""
        self._check_can_add(self.inputs, "analog output")
        added = []
        for p, virtual in expand(physical, name):
            self.device.check_output(p)
            if not low < high:
                raise DeviceError(DAQmxErrors.INVALID_ATTRIBUTE_VALUE, f"range [{low}, {high}] V")
            added.append(Channel(virtual, p, low, high))
        self._append(self.outputs, added)

    def set_input_range(self, channel: Channel, low: float, high: float) -> None:
        """``ai_min`` / ``ai_max`` set on a channel, checked as when it was added."""
        channel.low, channel.high = self._input_range(channel.physical, low, high)

    def _input_range(self, physical: str, low: float, high: float) -> tuple[float, float]:
        if not low < high:
            raise DeviceError(
                DAQmxErrors.INVALID_ATTRIBUTE_VALUE, f"range [{low}, {high}] V is empty"
            )
        largest = self.device.max_input_range
        for name, value in (("AI.Max", high), ("AI.Min", low)):
            if abs(value) > largest:
                raise DeviceError(
                    DAQmxErrors.INVALID_ATTRIBUTE_VALUE,
                    f"{physical}: requested value is not a supported value for this property. "
                    f"Property: {name}, Requested Value: {value:g}, Maximum Value: "
                    f"{largest:g}, Minimum Value: {-largest:g}",
                )
        return float(low), float(high)

    def _check_can_add(self, others: list[Channel], kind: str) -> None:
        self.check_not_running("adding a channel")
        if others:
            raise DeviceError(
                DAQmxErrors.MULTI_CHAN_TYPES_IN_TASK,
                f"Task cannot contain a channel of a different type: it has {len(others)} "
                f"channel(s) already and an {kind} channel was asked for",
            )

    def _append(self, channels: list[Channel], added: list[Channel]) -> None:
        known = {c.name for c in channels} | {c.physical for c in channels}
        for channel in added:
            if channel.name in known or channel.physical in known:
                raise DeviceError(
                    DAQmxErrors.CHAN_ALREADY_IN_TASK,
                    f"Specified channel cannot be added to the task, because a channel with the "
                    f"same name is already in the task: {channel.name!r}",
                )
        channels.extend(added)
        self.last_created = [c.name for c in added]

    def find(self, names: str) -> list[Channel]:
        """The channels a (flattened) name list gives; every channel for ""."""
        if not names:
            return list(self.channels)
        by_name = {c.name: c for c in self.channels}
        wanted = unflatten_channel_string(names)
        missing = [n for n in wanted if n not in by_name]
        if missing:
            raise DeviceError(
                DAQmxErrors.PHYSICAL_CHAN_DOES_NOT_EXIST,
                f"channel {missing[0]!r} is not in the task (channels: {', '.join(by_name)})",
            )
        return [by_name[n] for n in wanted]

    def read_channels(self) -> list[Channel]:
        """The channels a read returns (``in_stream.channels_to_read``; all by default)."""
        return self.find(", ".join(self.channels_to_read)) if self.channels_to_read else self.inputs

    # -- timing and buffers ----------------------------------------------------------------------

    def set_timing(
        self, rate: float, source: str, mode: int, samples: int, edge: int | None = None
    ) -> None:
        """The sample clock (``cfg_samp_clk_timing``), Hz; only the onboard clock."""
        self.check_not_running("configuring timing")
        if source not in ("", "OnboardClock"):
            raise not_modelled(f"sample clock source {source!r} (only the onboard clock)")
        kind = AcquisitionType(mode)
        if kind is AcquisitionType.HW_TIMED_SINGLE_POINT:
            raise not_modelled(
                "hardware-timed single-point sampling", DAQmxErrors.INVALID_ATTRIBUTE_VALUE
            )
        if not (math.isfinite(rate) and rate > 0.0):
            raise DeviceError(DAQmxErrors.INVALID_ATTRIBUTE_VALUE, f"sample rate {rate!r} Hz")
        if samples < 1:
            raise DeviceError(
                DAQmxErrors.INVALID_ATTRIBUTE_VALUE, f"samples per channel {samples} must be >= 1"
            )
        if edge is None:
            edge = (self.timing.edge if self.timing is not None else Edge.RISING).value
        self.timing = Timing(float(rate), kind, int(samples), Edge(edge))

    def timing_or_error(self) -> Timing:
        """The sample clock; -200452 when the task is timed on demand."""
        if self.timing is None:
            raise DeviceError(
                DAQmxErrors.ATTRIBUTE_NOT_SUPPORTED_IN_TASK_CONTEXT,
                "the task has no sample clock (on-demand timing): call cfg_samp_clk_timing",
            )
        return self.timing

    @property
    def input_buffer_size(self) -> int:
        """The input buffer per channel, samples, as DAQmx sizes it (0 on demand)."""
        if self.input_buffer is not None:
            return self.input_buffer
        if self.timing is None:
            return 0
        if self.timing.mode is AcquisitionType.FINITE:
            return self.timing.samples
        return max(self.timing.samples, default_input_buffer(self.timing.rate))

    @property
    def output_buffer_size(self) -> int:
        """The output buffer per channel, samples: what was written, or what was set."""
        if self.output_buffer is not None:
            return self.output_buffer
        return 0 if self.output is None else self.output.shape[1]

    def check_not_running(self, what: str) -> None:
        """-200479 while running."""
        if self.running:
            raise DeviceError(
                DAQmxErrors.CAN_NOT_PERFORM_OP_WHILE_TASK_RUNNING,
                f"Specified operation cannot be performed while the task is running: {what}",
            )

    # -- start and stop --------------------------------------------------------------------------

    def start(self) -> None:
        """Start acquiring or generating (nothing happens when already running)."""
        if self.running:
            return
        if not self.channels:
            raise DeviceError(
                DAQmxErrors.CAN_NOT_PERFORM_OP_WHEN_NO_CHANS_IN_TASK,
                "Specified operation cannot be performed when there are no channels in the task",
            )
        if self.inputs:
            self._start_input()
        else:
            self._start_output()
        self.running = True
        if self.every_n is not None or self.on_done is not None:
            self._events = _EventThread(self)
            self._events.start()

    def _start_input(self) -> None:
        device = self.device
        if self.timing is None:
            device.reserve("ai", self.name)
            return
        world_rate = device.world.settings.sample_rate
        step = world_rate / self.timing.rate
        if not (abs(step - round(step)) < 1e-9 and round(step) >= 1) or (
            round(step) > 1 and not device.runner_fed
        ):
            divisors = "" if not device.runner_fed else " or the rig's rate divided by an integer"
            raise DeviceError(
                DAQmxErrors.INVALID_ATTRIBUTE_VALUE,
                f"sample rate {self.timing.rate:g} Hz: the simulated device samples at the "
                f"world's {world_rate:g} Hz (daq.rate in the rig file){divisors}",
            )
        device.reserve("ai", self.name)
        channels = self.read_channels()
        finite = self.timing.mode is AcquisitionType.FINITE
        self.acquisition = device.start_input(
            Acquisition(
                [c.column for c in channels],
                np.array([c.low for c in channels]),
                np.array([c.high for c in channels]),
                start=0,
                total=self.timing.samples if finite else None,
                size=self.input_buffer_size,
                step=round(step),
            )
        )

    def _start_output(self) -> None:
        device = self.device
        device.reserve("ao", self.name)
        if self.timing is None:
            return
        if self.output is None:
            device.release("ao", self.name)
            raise DeviceError(
                DAQmxErrors.OUTPUT_BUFFER_EMPTY,
                "Generation cannot be started, because the output buffer is empty. Write "
                "data before starting a buffered generation.",
            )
        finite = self.timing.mode is AcquisitionType.FINITE
        data = self.output[0]
        if finite:
            data = np.resize(data, self.timing.samples)  # DAQmx regenerates up to the count
        device.start_output(data, self.timing.rate, finite=finite)

    def stop(self) -> None:
        """Stop: the input's buffer is gone, an output holds its last value."""
        if not self.running:
            return
        self.running, self.started_by_read = False, False
        events, self._events = self._events, None
        if events is not None:
            events.stop()
        if self.inputs:
            if self.acquisition is not None:
                self.device.stop_input(self.acquisition)
            self.device.release("ai", self.name)
        else:
            if self.timing is not None and self.output is not None:
                self.device.hold_output()
            self.device.release("ao", self.name)

    # -- reading ---------------------------------------------------------------------------------

    def read(self, count: int, timeout: float, fill_mode: int, out: np.ndarray) -> int:
        """DAQmx Read (analog, float64): ``count`` samples per channel into ``out``.

        -1 reads what is available (continuous) or the rest (finite). Returns the samples
        per channel read; a failed read raises with the samples read before it failed.
        """
        if not self.inputs:
            raise DeviceError(
                DAQmxErrors.READ_NO_INPUT_CHANS_IN_TASK,
                "Read cannot be performed because this task does not contain any input channels",
            )
        if not self.running:
            if not self.auto_start:
                raise DeviceError(
                    DAQmxErrors.CANNOT_READ_WHEN_AUTO_START_FALSE_AND_TASK_NOT_RUNNING_OR_COMMITTED,
                    "Read cannot be performed when the auto start input to DAQmx Read is false "
                    "and the task is not running",
                )
            self.start()
            self.started_by_read = True
        try:
            read = self._read(count, timeout, fill_mode, out)
        except BaseException:
            if self.started_by_read:
                self.stop()
            raise
        if self.started_by_read and (
            self.acquisition is None or self.acquisition.remaining() in (None, 0)
        ):
            self.stop()
        return read

    def _read(self, count: int, timeout: float, fill_mode: int, out: np.ndarray) -> int:
        channels = self.read_channels()
        if self.acquisition is None:  # on demand: the present value, count times
            count = max(count, 1)
            rows = self.device.sample_now(
                [c.column for c in channels],
                np.array([c.low for c in channels]),
                np.array([c.high for c in channels]),
            )
            self._deliver(np.repeat(rows, count, axis=0), fill_mode, out)
            return count
        acquisition = self.acquisition
        remaining = acquisition.remaining()
        if count == -1:
            count = (
                remaining
                if remaining is not None
                else (self.device.acquired(acquisition) - acquisition.read)
            )
        if remaining is not None and count > remaining:
            raise DeviceError(
                DAQmxErrors.SAMPLES_WILL_NEVER_BE_AVAILABLE,
                f"Attempted to read a sample beyond the final sample acquired: {count} samples "
                f"per channel asked for, {remaining} of the {acquisition.total} remain. The "
                "acquisition has stopped, therefore the sample specified by the combination of "
                "position and offset will never be available.",
            )
        if out.size < count * len(channels):
            raise DeviceError(
                DAQmxErrors.READ_BUFFER_TOO_SMALL,
                f"the read array holds {out.size} samples, {count * len(channels)} are needed",
            )
        rows, error = self.device.fetch(acquisition, count, timeout)
        self._deliver(rows, fill_mode, out)
        if error is not None:
            error.read = len(rows)
            raise error
        return len(rows)

    @staticmethod
    def _deliver(rows: np.ndarray, fill_mode: int, out: np.ndarray) -> None:
        """Samples x channels into ``out`` as DAQmx fills a C array."""
        flat = out.reshape(-1)
        if not np.shares_memory(flat, out):
            raise not_modelled("a read into a non-contiguous array")
        values = rows.T.ravel() if fill_mode == FillMode.GROUP_BY_CHANNEL.value else rows.ravel()
        flat[: values.size] = values

    def available(self) -> int:
        """``in_stream.avail_samp_per_chan``: acquired and not yet read."""
        acquisition = self.acquisition
        if not self.running or acquisition is None:
            return 0
        return self.device.acquired(acquisition) - acquisition.read

    def acquired(self) -> int:
        """``in_stream.total_samp_per_chan_acquired``."""
        acquisition = self.acquisition
        return 0 if acquisition is None else self.device.acquired(acquisition)

    # -- writing ---------------------------------------------------------------------------------

    def write(self, count: int, auto_start: bool, layout: int, data: np.ndarray) -> int:
        """DAQmx Write (analog, float64) of ``count`` samples per channel; returns ``count``."""
        if not self.outputs:
            raise DeviceError(
                DAQmxErrors.WRITE_NO_OUTPUT_CHANS_IN_TASK,
                "Write cannot be performed because this task does not contain any output channels",
            )
        width = len(self.outputs)
        volts = np.asarray(data, dtype=float).reshape(-1)[: count * width]
        if volts.size != count * width or count < 1:
            raise DeviceError(
                DAQmxErrors.INCONSISTENT_NUM_SAMPLES_TO_WRITE,
                f"{volts.size} values for {count} samples per channel on {width} channel(s)",
            )
        grid = (
            volts.reshape(width, count)
            if layout == FillMode.GROUP_BY_CHANNEL.value
            else (volts.reshape(count, width).T)
        )
        for channel, row in zip(self.outputs, grid, strict=True):
            if row.min() < channel.low or row.max() > channel.high:
                raise DeviceError(
                    DAQmxErrors.INVALID_AO_DATA_WRITE,
                    f"AO data [{row.min():.4g}, {row.max():.4g}] V is beyond the channel's "
                    f"range [{channel.low:g}, {channel.high:g}] V",
                )
        if self.timing is None:  # on demand: each value is output at once, the last one stays
            started = not self.running
            if started and not auto_start:
                raise DeviceError(
                    DAQmxErrors.CANNOT_WRITE_WHEN_AUTO_START_FALSE_AND_TASK_NOT_RUNNING,
                    "Write cannot be performed when the auto start input to DAQmx Write is false, "
                    "the task is not running, and timing is on demand",
                )
            self.start()
            self.device.start_output(grid[0, -1:].copy(), 1.0)
            if started:
                self.stop()
            return count
        if self.running:
            raise not_modelled("writing to a running buffered output (stop it, write, start)")
        self.output = grid.copy()
        if auto_start:
            self.start()
        return count

    def generated(self) -> int:
        """``out_stream.total_samp_per_chan_generated``."""
        return self.device.output_generated() if self.running and self.timing else 0

    # -- done ------------------------------------------------------------------------------------

    def is_done(self) -> bool:
        """A finite task that has acquired or generated its samples, or one not running."""
        if not self.running:
            return True
        acquisition = self.acquisition
        if acquisition is not None and acquisition.lost:
            raise self.device._loss(acquisition)
        if self.timing is None or self.timing.mode is not AcquisitionType.FINITE:
            return False
        if acquisition is not None:
            return self.device.acquired(acquisition) >= acquisition.total
        return self.device.output_done()

    def wait_until_done(self, timeout: float) -> None:
        """Wait (wall time; -1 for ever) until :meth:`is_done`; -200560 at the timeout."""
        deadline = math.inf if timeout < 0 else time.monotonic() + timeout
        while not self.is_done():
            if time.monotonic() >= deadline:
                raise DeviceError(
                    DAQmxErrors.WAIT_UNTIL_DONE_DOES_NOT_INDICATE_DONE,
                    f"Wait Until Done did not indicate that the task was done within the "
                    f"specified timeout ({timeout:g} s)",
                )
            time.sleep(POLL_S)


class _EventThread:
    """Calls a task's every-N-samples and done callbacks as the card acquires or generates."""

    def __init__(self, task: SimTask) -> None:
        self.task = task
        self._stopping = threading.Event()
        self._thread = threading.Thread(target=self._run, name=f"DAQmx events {task.name}")

    def start(self) -> None:
        self._thread.start()

    def stop(self) -> None:
        self._stopping.set()
        if self._thread is not threading.current_thread():
            self._thread.join()

    def _run(self) -> None:
        task = self.task
        every = task.every_n
        boundary = every[0] if every is not None else None
        while not self._stopping.is_set():
            acquisition = task.acquisition
            if acquisition is not None and boundary is not None:
                if acquisition.total is not None and boundary > acquisition.total:
                    boundary = None
                    continue
                deadline = time.monotonic() + 0.05
                if task.device.wait_acquired(acquisition, boundary, deadline) and not (
                    self._stopping.is_set() or acquisition.stopped
                ):
                    n, callback, data = every  # type: ignore[misc]
                    _call(callback, task.handle, 1, n, data)
                    boundary += n
                continue
            if task.on_done is not None and _done_quietly(task):
                callback, data = task.on_done
                _call(callback, task.handle, 0, data)
                return
            self._stopping.wait(POLL_S)


def _done_quietly(task: SimTask) -> bool:
    try:
        return task.timing is not None and task.is_done()
    except DeviceError:
        return True


def _call(callback: Callable[..., Any], *args: Any) -> None:
    """A callback's exception is printed, as from a C callback, and the events go on."""
    try:
        callback(*args)
    except Exception:
        traceback.print_exc(file=sys.stderr)
