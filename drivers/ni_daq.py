"""Eddy-current channels on an NI-DAQmx device: a continuous, gap-free acquisition.

One continuous analog-input task (1 kHz by default, as in the thesis) reads the
anti-node probe, the node probe and the excitation reference. An acquisition thread
reads fixed-size blocks with ``AnalogMultiChannelReader.read_many_sample`` into a
preallocated buffer, converts volts to each channel's unit (m for a probe) with its
sensitivity and offset, and queues :class:`~drivers.interfaces.Block` objects whose
sample indices follow without gaps. A buffer overflow (DAQmx error -200279) is a
:class:`DataLossError`, a read timeout an :class:`InstrumentTimeout`: both end the
acquisition and reach the reader of the blocks.

Without the NI-DAQmx driver, ``import nidaqmx`` works but ``nidaqmx.Task()`` raises
``DaqNotFoundError``, which is not a ``DaqError``; both become a CommunicationError
that says so.
"""

import math
import queue
import threading
from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import Any

import nidaqmx
import nidaqmx.errors
import numpy as np
from nidaqmx.constants import AcquisitionType, TerminalConfiguration
from nidaqmx.error_codes import DAQmxErrors
from nidaqmx.stream_readers import AnalogMultiChannelReader

from drivers.interfaces import (
    Block,
    Channel,
    CommunicationError,
    DataLossError,
    InstrumentError,
    InstrumentTimeout,
    InterlockError,
    reads,
    removes_energy,
)

MODEL = "NI-DAQmx"

_NO_DRIVER_REMEDY = (
    "install the NI-DAQmx driver from ni.com on this computer (the Python package "
    "nidaqmx alone is not enough), or use the simulated rig"
)


@dataclass(frozen=True)
class NidaqmxApi:
    """The entry points of the ``nidaqmx`` package the drivers use (replaced in tests).

    Attributes:
        task: makes a task from a name (``nidaqmx.Task``).
        multi_channel_reader: makes a reader from a task's ``in_stream``.
    """

    task: Callable[[str], Any] = nidaqmx.Task
    multi_channel_reader: Callable[[Any], Any] = AnalogMultiChannelReader


@dataclass(frozen=True)
class NiChannel:
    """An analog-input channel: where it is wired and how it is read.

    Attributes:
        channel: name, unit and calibration (volts to unit).
        physical_channel: DAQmx name, e.g. ``"Dev1/ai0"``.
        terminal: a ``TerminalConfiguration`` member name: DIFF, RSE, NRSE, PSEUDO_DIFF, DEFAULT.
        min_voltage, max_voltage: input range, V (the device picks its gain from it).
        config_key: where the channel is configured, named by errors (e.g. the rig file's
            ``daq.channels[0]``); empty for none.
    """

    channel: Channel
    physical_channel: str
    terminal: str = "DIFF"
    min_voltage: float = -10.0
    max_voltage: float = 10.0
    config_key: str = ""

    def __post_init__(self) -> None:
        if self.terminal not in TerminalConfiguration.__members__:
            choices = ", ".join(TerminalConfiguration.__members__)
            raise ValueError(f"terminal {self.terminal!r} is not one of {choices}")
        if not self.min_voltage < self.max_voltage:
            raise ValueError(
                f"channel {self.channel.name!r}: range [{self.min_voltage}, {self.max_voltage}] V "
                "is empty"
            )


@dataclass(frozen=True)
class NiDaqSettings:
    """Task settings.

    Attributes:
        channels: the channels, in column order.
        rate: sample rate, Hz (thesis: 1 kHz).
        samples_per_block: samples per channel in each Block.
        buffer_samples: DAQmx input buffer per channel; at least two blocks.
        read_timeout: longest wait for one block beyond its own duration, s.
        queue_blocks: blocks held for a slow reader before the thread waits.
        task_name: DAQmx task name.
    """

    channels: tuple[NiChannel, ...]
    rate: float = 1000.0
    samples_per_block: int = 100
    buffer_samples: int = 10_000
    read_timeout: float = 2.0
    queue_blocks: int = 600
    task_name: str = "labgyro-eddy-current"

    def __post_init__(self) -> None:
        names = [ni.channel.name for ni in self.channels]
        if not names or len(set(names)) != len(names):
            raise ValueError(f"channel names {names} must be present and unique")
        if not (math.isfinite(self.rate) and self.rate > 0.0):
            raise ValueError(f"sample rate {self.rate!r} Hz must be finite and > 0")
        if self.samples_per_block < 1 or self.buffer_samples < 2 * self.samples_per_block:
            raise ValueError(
                f"buffer of {self.buffer_samples} samples must hold at least two blocks of "
                f"{self.samples_per_block} (>= 1) samples"
            )
        if not (self.read_timeout > 0.0 and self.queue_blocks >= 1):
            raise ValueError("read_timeout must be > 0 s and queue_blocks >= 1")

    @property
    def block_duration(self) -> float:
        """Duration of one block, s."""
        return self.samples_per_block / self.rate


def eddy_current_channels(
    antinode: Channel,
    node: Channel,
    excitation: Channel | None = None,
    *,
    device: str = "Dev1",
    terminal: str = "DIFF",
    voltage_range: float = 10.0,
) -> tuple[NiChannel, ...]:
    """The rig's channels: anti-node probe on ai0, node probe on ai1, excitation reference on ai2.

    ``excitation`` defaults to a channel ``"excitation"`` in V, uncalibrated.
    """
    excitation = excitation or Channel("excitation", "V")
    return tuple(
        NiChannel(channel, f"{device}/ai{index}", terminal, -voltage_range, voltage_range)
        for index, channel in enumerate((antinode, node, excitation))
    )


def create_task(api: NidaqmxApi, name: str, instrument: str) -> Any:
    """A new DAQmx task, or a CommunicationError naming the missing driver."""
    try:
        return api.task(name)
    except (nidaqmx.errors.DaqNotFoundError, nidaqmx.errors.DaqNotSupportedError) as error:
        raise CommunicationError(
            instrument,
            f"Task({name!r})",
            f"the NI-DAQmx driver is not available ({error})",
            _NO_DRIVER_REMEDY,
        ) from error
    except nidaqmx.errors.DaqError as error:
        raise translate_daq_error(error, instrument, f"Task({name!r})") from error


def translate_daq_error(
    error: nidaqmx.errors.DaqError, instrument: str, command: str
) -> InstrumentError:
    """The InstrumentError for a DAQmx error: overflow, timeout, or any other failure."""
    if error.error_code == DAQmxErrors.SAMPLES_NO_LONGER_AVAILABLE:
        return DataLossError(
            instrument,
            command,
            f"the input buffer overflowed, samples were lost (DAQmx {error.error_code})",
            "raise daq.buffer_samples in the rig file, keep the reader of the blocks up "
            "with the acquisition, or lower the sample rate",
        )
    if error.error_code == DAQmxErrors.SAMPLES_NOT_YET_AVAILABLE:
        return InstrumentTimeout(
            instrument,
            command,
            f"the samples did not arrive in time (DAQmx {error.error_code})",
            "check that the device is connected and its sample clock runs; raise read_timeout",
        )
    first_line = str(error).splitlines()[0] if str(error) else ""
    return CommunicationError(
        instrument,
        command,
        f"DAQmx error {error.error_code}: {first_line}",
        "check the device name and channels in NI MAX, the wiring and the input ranges",
    )


def stop_and_close(task: Any, instrument: str) -> None:
    """Stop ``task`` and release it (released even when stopping fails)."""
    try:
        task.stop()
    except nidaqmx.errors.DaqError as error:
        raise translate_daq_error(error, instrument, "stop") from error
    finally:
        task.close()


class NiDaq:
    """The eddy-current channels behind the DAQ interface."""

    def __init__(
        self, settings: NiDaqSettings, *, api: NidaqmxApi | None = None, name: str = MODEL
    ) -> None:
        """Prepare the acquisition; nothing touches the device before :meth:`start`."""
        self.settings = settings
        self.name = name
        self._api = api or NidaqmxApi()
        self._task: Any = None
        self._thread: threading.Thread | None = None
        self._blocks: queue.Queue[Block | BaseException] = queue.Queue(settings.queue_blocks)
        self._stopping = threading.Event()
        self._stop_lock = threading.Lock()
        self._failure: BaseException | None = None
        self._failure_delivered = False

    @property
    def channels(self) -> tuple[Channel, ...]:
        """The channels, in column order."""
        return tuple(ni.channel for ni in self.settings.channels)

    @reads
    def only(self, name: str) -> "NiDaq":
        """The same device and settings reading channel ``name`` alone (bring-up, one by one)."""
        ni = next(ni for ni in self.settings.channels if ni.channel.name == name)
        alone = replace(self.settings, channels=(ni,))
        return NiDaq(alone, api=self._api, name=f"{self.name} {name}")

    @property
    def rate(self) -> float:
        """Sample rate, Hz."""
        return self.settings.rate

    @property
    def acquiring(self) -> bool:
        """Started and not stopped."""
        return self._thread is not None

    @reads
    def start(self) -> None:
        """Configure and start the task and the acquisition thread."""
        if self._thread is not None:
            raise InterlockError(self.name, "start", "already acquiring", "call stop() first")
        settings = self.settings
        task = create_task(self._api, settings.task_name, self.name)
        command, configuring = "configure", None
        try:
            for ni in settings.channels:
                command, configuring = f"add_ai_voltage_chan({ni.physical_channel!r})", ni
                task.ai_channels.add_ai_voltage_chan(
                    ni.physical_channel,
                    name_to_assign_to_channel=ni.channel.name,
                    terminal_config=TerminalConfiguration[ni.terminal],
                    min_val=ni.min_voltage,
                    max_val=ni.max_voltage,
                )
            command, configuring = f"cfg_samp_clk_timing({settings.rate!r})", None
            task.timing.cfg_samp_clk_timing(
                settings.rate,
                sample_mode=AcquisitionType.CONTINUOUS,
                samps_per_chan=settings.buffer_samples,
            )
            # In continuous mode DAQmx takes the larger of samps_per_chan and its default
            # for the rate (10 000 samples at 101 S/s to 10 kS/s): set the buffer itself.
            command = f"in_stream.input_buf_size = {settings.buffer_samples}"
            task.in_stream.input_buf_size = settings.buffer_samples
            reader = self._api.multi_channel_reader(task.in_stream)
            command = "start"
            task.start()
        except nidaqmx.errors.DaqError as error:
            task.close()
            failure = translate_daq_error(error, self.name, command)
            if configuring is not None and configuring.config_key:
                key = configuring.config_key
                failure = type(failure)(
                    failure.instrument,
                    failure.command,
                    failure.problem,
                    f"{failure.remedy}; this channel is read in {configuring.terminal} over "
                    f"+-{configuring.max_voltage:g} V, set by {key}.terminal and "
                    f"{key}.voltage_range in the rig file",
                )
            raise failure from error
        self._task = task
        self._stopping.clear()
        self._blocks = queue.Queue(settings.queue_blocks)
        self._failure, self._failure_delivered = None, False
        self._thread = threading.Thread(
            target=self._acquire, args=(reader,), name=f"{self.name} acquisition", daemon=True
        )
        self._thread.start()

    @reads
    def read_block(self, timeout: float | None = None) -> Block:
        """The next block; waits at most ``timeout`` s (default: one block plus read_timeout).

        Raises the acquisition's error (DataLossError on overflow, InstrumentTimeout, ...)
        once it is reached, InstrumentTimeout when no block comes in time, InterlockError
        when not acquiring.
        """
        if self._thread is None:
            raise InterlockError(self.name, "read_block", "not acquiring", "call start() first")
        if timeout is None:
            timeout = self.settings.block_duration + self.settings.read_timeout
        if self._failure_delivered and self._failure is not None:
            raise self._failure
        try:
            item = self._blocks.get(timeout=timeout)
        except queue.Empty:
            raise InstrumentTimeout(
                self.name,
                "read_block",
                f"no block within {timeout:g} s",
                "check that the acquisition thread runs and the device delivers samples",
            ) from None
        if isinstance(item, BaseException):
            self._failure_delivered = True
            raise item
        return item

    @removes_energy
    def stop(self) -> None:
        """Stop the thread and the task, and drop unread blocks.

        Raises the acquisition's error if it was never delivered by :meth:`read_block`.
        Safe from any thread: a second caller waits for the first stop.
        """
        with self._stop_lock:
            thread, task = self._thread, self._task
            if thread is None:
                return
            self._stopping.set()
            thread.join()
            self._thread, self._task = None, None
            stop_and_close(task, self.name)
        if self._failure is not None and not self._failure_delivered:
            raise self._failure

    @removes_energy
    def safe_state(self) -> None:
        """The DAQ's safe state: stopped."""
        self.stop()

    @removes_energy
    def close(self) -> None:
        """Stop; the task is released."""
        self.stop()

    def _acquire(self, reader: Any) -> None:
        settings = self.settings
        n = settings.samples_per_block
        names = tuple(channel.name for channel in self.channels)
        units = tuple(channel.unit for channel in self.channels)
        sensitivity = np.array([channel.sensitivity for channel in self.channels])
        offset = np.array([channel.offset for channel in self.channels])
        buffer = np.empty((len(names), n), dtype=np.float64)
        index = 0
        try:
            while not self._stopping.is_set():
                reader.read_many_sample(
                    buffer,
                    number_of_samples_per_channel=n,
                    timeout=settings.block_duration + settings.read_timeout,
                )
                data = (buffer.T - offset) / sensitivity
                self._hand_over(Block(index, settings.rate, names, units, data))
                index += n
        except nidaqmx.errors.DaqError as error:
            command = f"read_many_sample at sample {index}"
            self._fail(translate_daq_error(error, self.name, command))
        except Exception as error:  # handed to the reader of the blocks, never dropped
            self._fail(error)

    def _fail(self, error: BaseException) -> None:
        self._failure = error
        self._hand_over(error)

    def _hand_over(self, item: Block | BaseException) -> None:
        """Queue ``item``, waiting while the queue is full unless stopping."""
        while not self._stopping.is_set():
            try:
                self._blocks.put(item, timeout=self.settings.read_timeout)
                return
            except queue.Full:
                continue
