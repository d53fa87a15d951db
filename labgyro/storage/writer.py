"""The streaming writer of run files: its own thread behind a bounded queue, SWMR, crash-safe.

The file's whole layout is created first (HDF5 cannot add objects or attributes once
SWMR writing has started), then SWMR mode is switched on and a thread appends each
block, event and segment and flushes the file after each. Readers in other processes
(:class:`labgyro.storage.reader.RunReader`) can open the file while it grows; a
process killed at any moment leaves a readable file holding every block flushed so
far, with status ``running``. The status slot is rewritten in place, so the final
status can be recorded even when the disk is full::

    with RunWriter.create(folder, metadata, daq.channels, daq.rate) as run:
        for block in blocks:
            run.append_block(block)
            run.log_event(event)

Leaving the ``with`` block normally records ``complete``; through KeyboardInterrupt,
``aborted``; through any other exception, ``failed`` with the exception as the reason
(the exception propagates). A failure of the writer itself (disk full, ...) stops the
run: the next call of the producer raises :class:`RunWriteError`, the data flushed so
far stays readable, and the status is ``failed`` with the reason.

A full disk is not waited for: HDF5 failing a flush for want of space leaves the file's
status unwritten (and has crashed the process at exit). The writer keeps a reserve
free on the file's disk instead: a run does not start with less than ``reserve_bytes``
free, and it stops, recording ``failed``, as soon as a block would leave less.
"""

import atexit
import contextlib
import math
import platform
import queue
import shutil
import threading
import weakref
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any, Self

import h5py
import numpy as np

import labgyro
from drivers.interfaces import Block, Channel
from labgyro.errors import InputError
from labgyro.storage import schema
from labgyro.storage.naming import new_file
from labgyro.storage.schema import Event, RunMetadata, RunStatus, describe

if TYPE_CHECKING:
    from drivers.transport import Exchange

#: Target size of one chunk of the samples dataset, bytes.
CHUNK_BYTES = 1 << 18
#: Free space kept on the run file's disk, bytes: room for the status and the metadata.
RESERVE_BYTES = 16 << 20
#: Producer's wait between checks that the writer thread is still alive, s.
_POLL_S = 0.1

_open_writers: "weakref.WeakSet[RunWriter]" = weakref.WeakSet()


class RunWriteError(RuntimeError):
    """The writer could not write the run file; the run stopped with the data so far kept."""


class WriterBehindError(RunWriteError):
    """The disk did not keep up: more samples wait for the writer than its memory budget."""


class DiskReserveError(RunWriteError):
    """The run file's disk has less free space than the writer keeps in reserve."""


def free_bytes(directory: Path) -> int:
    """Free space on the disk holding ``directory``, bytes."""
    return shutil.disk_usage(directory).free


def _size(size: float) -> str:
    return f"{size / (1 << 20):.1f} MiB" if size >= 1 << 20 else f"{size / 1024:.1f} KiB"


#: What to do when the run file's disk is (nearly) full.
DISK_REMEDY = "free space on that disk, or set data_directory (or --output) to another one"


def check_reserve(directory: Path, needed: int, reserve: int, free: Callable[[Path], int]) -> None:
    """DiskReserveError unless ``needed`` bytes leave ``reserve`` bytes free in ``directory``."""
    available = free(directory)
    if available - needed < reserve:
        more = f"; writing {_size(needed)} more would leave" if needed else ","
        raise DiskReserveError(
            f"the disk holding {directory} has {_size(available)} free{more} less than the "
            f"{_size(reserve)} a run file keeps in reserve. Remedy: {DISK_REMEDY}"
        )


class RunWriter:
    """Writes one run file from a producer thread's blocks and events (see module docstring).

    Create it with :meth:`create`. ``append_block`` and ``log_event`` only queue; the
    writer thread writes and flushes. :attr:`flushed_samples` and :meth:`sync` tell what
    is safely on disk.
    """

    def __init__(
        self,
        file: h5py.File,
        path: Path,
        channels: Sequence[Channel],
        rate: float,
        start_index: int,
        queue_items: int,
        reserve_bytes: int = RESERVE_BYTES,
        free: Callable[[Path], int] = free_bytes,
        memory_budget: int | None = None,
    ) -> None:
        """Take over ``file``, whose layout is complete and which is in SWMR mode (use create).

        ``reserve_bytes``: the free space to keep on the file's disk; ``free`` measures it.
        ``memory_budget``: see :meth:`create`.
        """
        self.path = path
        self._reserve_bytes, self._free = reserve_bytes, free
        self.channel_names = tuple(channel.name for channel in channels)
        self.units = tuple(channel.unit for channel in channels)
        self.rate = rate
        self._file = file
        self._samples = file[schema.DATA]
        #: Bytes of one chunk of samples: what a block may allocate beyond its own size.
        self._chunk_bytes = (
            self._samples.chunks[0] * self._samples.shape[1] * self._samples.dtype.itemsize
        )
        self._event_times = file[schema.EVENT_TIMES]
        self._event_ends = file[schema.EVENT_ENDS]
        self._event_records = file[schema.EVENT_RECORDS]
        self._status = file[schema.STATUS]
        self._segments = file[schema.SEGMENTS]
        self._queue: queue.Queue = queue.Queue(maxsize=0 if memory_budget else queue_items)
        self.memory_budget = memory_budget
        self._waiting_bytes = 0
        self._next_index = start_index
        self._queued = 0
        self._done = 0
        self._progress = threading.Condition()
        self._flushed_samples = 0
        self._failure: BaseException | None = None
        self._failed_status_recorded = False
        self._closed = False
        self._thread = threading.Thread(target=self._work, name=f"writer {path.name}", daemon=True)
        self._thread.start()
        _open_writers.add(self)

    @classmethod
    def create(
        cls,
        directory: Path,
        metadata: RunMetadata,
        channels: Sequence[Channel],
        rate: float,
        *,
        start_index: int = 0,
        prefix: str = "run",
        queue_items: int = 64,
        chunk_rows: int | None = None,
        reserve_bytes: int = RESERVE_BYTES,
        free: Callable[[Path], int] = free_bytes,
        memory_budget: int | None = None,
    ) -> Self:
        """Start a new run file ``prefix-<UTC time>.h5`` in ``directory`` (never an existing one).

        ``channels`` and ``rate`` (Hz) are the DAQ's; the first block must start at
        ``start_index``. At most ``queue_items`` blocks and events wait for the writer
        before ``append_block`` blocks the producer. ``chunk_rows``: samples per HDF5
        chunk (default: about 256 KiB per chunk). ``reserve_bytes``: free space kept on
        the disk (DiskReserveError, before the file is made, when there is less); ``free``
        measures it. ``memory_budget`` (bytes): instead of blocking the producer, blocks
        wait for the writer up to that many bytes, and a block beyond it is refused with
        WriterBehindError (the acquisition pump, which must never wait).
        """
        channels = tuple(channels)
        _check_channels(channels, rate, start_index)
        if queue_items < 1:
            raise InputError(f"queue length {queue_items!r} must be >= 1")
        if chunk_rows is None:
            chunk_rows = max(1, CHUNK_BYTES // (8 * len(channels)))
        elif chunk_rows < 1:
            raise InputError(f"chunk rows {chunk_rows!r} must be >= 1")
        check_reserve(Path(directory), 0, reserve_bytes, free)
        path = new_file(directory, prefix)
        if path.stat().st_size != 0:  # new_file created it empty and exclusively
            raise FileExistsError(f"{describe(path)} is not the empty file just created")
        file = h5py.File(path, "w", libver=schema.LIBVER)
        try:
            _create_layout(file, metadata, channels, rate, start_index, chunk_rows)
            file.swmr_mode = True
        except BaseException:
            file.close()
            path.unlink()  # the file this call created, left without a usable layout
            raise
        return cls(
            file, path, channels, rate, start_index, queue_items, reserve_bytes, free, memory_budget
        )

    # -- producer side -------------------------------------------------------------------

    def append_block(self, block: Block) -> None:
        """Queue ``block``, which must continue the previous one without a gap.

        Blocks while the queue is full; raises RunWriteError once the writer has failed.
        """
        self._check_open()
        if block.channels != self.channel_names or block.units != self.units:
            raise InputError(
                f"block channels {block.channels} in {block.units} differ from the run's "
                f"{self.channel_names} in {self.units}"
            )
        if block.rate != self.rate:
            raise InputError(
                f"block rate {block.rate!r} Hz differs from the run's {self.rate!r} Hz"
            )
        if block.start_index != self._next_index:
            raise InputError(
                f"block starts at sample {block.start_index}, but the run continues at sample "
                f"{self._next_index}: a gap or overlap is not stored"
            )
        data = np.array(block.data, dtype=np.float64, order="C", copy=True)
        if self.memory_budget is not None:
            self._reserve_memory(data.nbytes)
        self._put(("block", data))
        self._next_index = block.next_index

    def log_event(self, event: Event) -> None:
        """Queue one event-log entry (a command and its reply); see :meth:`log_exchange`."""
        self._check_open()
        self._put(("event", event))

    def log_segment(self, label: str, start: int, stop: int, tags: dict[str, Any]) -> None:
        """Queue a row of the segment table: samples [start, stop) recorded as ``label`` at
        the set point ``tags`` (SI). InputError for a label or tags too long to store."""
        self._check_open()
        self._put(("segment", schema.segment_row(label, start, stop, tags)))

    def log_exchange(self, exchange: "Exchange") -> None:
        """Queue a ``drivers.transport.Exchange``: usable as a transport's ``on_exchange``."""
        self.log_event(Event.from_exchange(exchange))

    def wait_for_room(self, nbytes: int, timeout: float) -> bool:
        """Wait up to ``timeout`` s until at most ``nbytes`` of samples wait for the disk.

        True once they do, or once writing has failed (the next block raises that). A
        producer on virtual time, which nothing hurries, waits here instead of passing
        the memory budget.
        """
        with self._progress:
            return self._progress.wait_for(
                lambda: self._waiting_bytes <= nbytes or self._failure is not None, timeout
            )

    @property
    def flushed_samples(self) -> int:
        """Samples per channel written and flushed to the file so far."""
        return self._flushed_samples

    def sync(self, timeout: float | None = None) -> None:
        """Wait until everything queued so far is flushed; raise RunWriteError if writing failed.

        Raises TimeoutError after ``timeout`` s.
        """
        with self._progress:
            target = self._queued
            finished = self._progress.wait_for(
                lambda: self._done >= target or self._failure is not None, timeout
            )
        self._raise_failure()
        if not finished:
            raise TimeoutError(f"{describe(self.path)}: not flushed within {timeout} s")

    def close(self, status: RunStatus = RunStatus.COMPLETE, reason: str = "") -> None:
        """Write what is queued, record ``status``, ``reason`` and the end time, close the file.

        Raises RunWriteError if writing failed (the status is then ``failed``).
        Closing again does nothing.
        """
        if self._closed:
            return
        self._closed = True
        _open_writers.discard(self)
        if self._failure is None:
            self._put(("close", RunStatus(status), reason))
        self._thread.join()
        self._raise_failure()

    def __enter__(self) -> Self:
        return self

    def __exit__(self, kind, error, traceback) -> None:
        if kind is None:
            self.close(RunStatus.COMPLETE)
            return
        if issubclass(kind, KeyboardInterrupt):
            status, reason = RunStatus.ABORTED, "interrupted (KeyboardInterrupt)"
        else:
            status, reason = RunStatus.FAILED, f"{kind.__name__}: {error}"
        try:
            self.close(status, reason)
        except RunWriteError as failure:  # the propagating error stays the one raised
            if error.__cause__ is not failure.__cause__:
                error.add_note(f"and the run file could not be completed: {failure}")

    def _check_open(self) -> None:
        if self._closed:
            raise InputError(f"{describe(self.path)} is closed; nothing more can be written")
        self._raise_failure()

    def _reserve_memory(self, nbytes: int) -> None:
        """Count ``nbytes`` as waiting; WriterBehindError beyond the memory budget."""
        with self._progress:
            waiting = self._waiting_bytes
            if waiting + nbytes > self.memory_budget:
                raise WriterBehindError(
                    f"writing {describe(self.path)} fell behind the acquisition: "
                    f"{_size(waiting)} of samples wait for the disk, and the next block would "
                    f"pass the memory budget of {_size(self.memory_budget)}; every sample "
                    "before that block is written and kept. Remedy: write run files to a "
                    "faster local disk, or lower the sample rate"
                )
            self._waiting_bytes = waiting + nbytes

    def _put(self, item: tuple) -> None:
        while True:
            self._raise_failure()
            try:
                self._queue.put(item, timeout=_POLL_S)
            except queue.Full:
                continue
            with self._progress:
                self._queued += 1
            return

    def _raise_failure(self) -> None:
        failure = self._failure
        if failure is None:
            return
        marked = (
            "the run is marked failed"
            if self._failed_status_recorded
            else "recording the failed status failed too: the file's status still reads running"
        )
        remedy = "" if isinstance(failure, DiskReserveError) else f". Remedy: {DISK_REMEDY}"
        raise RunWriteError(
            f"writing {describe(self.path)} failed after {self._flushed_samples} samples per "
            f"channel ({type(failure).__name__}: {failure}); the samples so far are kept and "
            f"{marked}{remedy}"
        ) from failure

    # -- writer thread -------------------------------------------------------------------

    def _work(self) -> None:
        try:
            while True:
                kind, *payload = self._queue.get()
                if kind == "block":
                    self._write_block(payload[0])
                    with self._progress:
                        self._waiting_bytes -= payload[0].nbytes
                elif kind == "event":
                    self._write_event(payload[0])
                elif kind == "segment":
                    self._write_segment(payload[0])
                else:
                    self._finish(*payload)
                    return
                self._file.flush()
                self._flushed_samples = self._samples.shape[0]
                with self._progress:
                    self._done += 1
                    self._progress.notify_all()
        except BaseException as failure:  # recorded, and raised in the producer's thread
            self._fail(failure)

    def _write_block(self, data: np.ndarray) -> None:
        samples = self._samples
        needed = data.nbytes + self._chunk_bytes
        check_reserve(self.path.parent, needed, self._reserve_bytes, self._free)
        before = samples.shape[0]
        samples.resize(before + data.shape[0], axis=0)
        try:
            samples[before:] = data
        except BaseException:
            samples.resize(before, axis=0)
            raise

    def _write_event(self, event: Event) -> None:
        line = np.frombuffer(event.to_line(), dtype=np.uint8)
        count, size = self._event_times.shape[0], self._event_records.shape[0]
        self._event_records.resize(size + line.size, axis=0)
        self._event_records[size:] = line
        self._event_ends.resize(count + 1, axis=0)
        self._event_ends[count] = size + line.size
        self._event_times.resize(count + 1, axis=0)  # last: a reader counts events by time_s
        self._event_times[count] = event.time_s

    def _write_segment(self, row: np.ndarray) -> None:
        count = self._segments.shape[0]
        self._segments.resize(count + 1, axis=0)
        self._segments[count] = row

    def _finish(self, status: RunStatus, reason: str) -> None:
        self._status[()] = schema.status_record(status, schema.utc_now(), reason)
        self._file.close()

    def _fail(self, failure: BaseException) -> None:
        try:
            self._status[()] = schema.status_record(
                RunStatus.FAILED, schema.utc_now(), f"{type(failure).__name__}: {failure}"
            )
            self._file.flush()
            self._failed_status_recorded = True
        except Exception as second:
            failure.add_note(f"recording the failed status also failed: {second}")
        finally:
            try:
                self._file.close()
            except Exception as third:
                failure.add_note(f"closing the file also failed: {third}")
            with self._progress:
                self._failure = failure
                self._progress.notify_all()


def _check_channels(channels: tuple[Channel, ...], rate: float, start_index: int) -> None:
    if not channels:
        raise InputError("a run needs at least one channel")
    names = [channel.name for channel in channels]
    if len(set(names)) != len(names):
        raise InputError(f"channel names {names} must be distinct")
    if not (isinstance(rate, int | float) and math.isfinite(rate) and rate > 0.0):
        raise InputError(f"sample rate {rate!r} Hz must be finite and > 0")
    if start_index < 0:
        raise InputError(f"start index {start_index!r} must be >= 0")


def _create_layout(
    file: h5py.File,
    metadata: RunMetadata,
    channels: tuple[Channel, ...],
    rate: float,
    start_index: int,
    chunk_rows: int,
) -> None:
    """Every object of the file, before SWMR mode (no object can be added afterwards)."""
    file.attrs.update(
        schema=schema.SCHEMA,
        schema_version=schema.SCHEMA_VERSION,
        labgyro_version=labgyro.__version__,
        package_versions=schema.to_json("package versions", _package_versions()),
        start_utc=schema.utc_now(),
        host=metadata.host,
        protocol=metadata.protocol,
        protocol_parameters=schema.to_json("protocol parameters", metadata.protocol_parameters),
        rig_config=schema.to_json("rig configuration", metadata.rig_config),
        backend=metadata.backend.value,
        seeds=schema.to_json("seeds", metadata.seeds),
        operator_notes=metadata.operator_notes,
        NX_class="NXroot",
        default="samples",
    )
    status = file.create_dataset(schema.STATUS, data=schema.status_record(RunStatus.RUNNING))
    status.attrs["units"] = schema.TEXT_UNITS
    group = file.create_group(schema.SAMPLES)
    group.attrs.update(NX_class="NXdata", signal="data")
    samples = group.create_dataset(
        "data",
        shape=(0, len(channels)),
        maxshape=(None, len(channels)),
        chunks=(chunk_rows, len(channels)),
        dtype=np.float64,
    )
    samples.attrs.update(
        units=[channel.unit for channel in channels],
        channels=[channel.name for channel in channels],
        rate_hz=float(rate),
        start_index=start_index,
        t0_s=start_index / rate,
        sensitivity_v_per_unit=[channel.sensitivity for channel in channels],
        offset_v=[channel.offset for channel in channels],
        input_range_v=[channel.input_range or np.nan for channel in channels],
        calibration="value = (voltage - offset_v) / sensitivity_v_per_unit",
    )
    events = file.create_group(schema.EVENTS)
    for name, dtype, units, chunk in [
        ("time_s", np.float64, "s", 1024),
        ("record_end", np.int64, "byte", 1024),
        ("records", np.uint8, "UTF-8 JSON lines", 1 << 16),
    ]:
        dataset = events.create_dataset(
            name, shape=(0,), maxshape=(None,), chunks=(chunk,), dtype=dtype
        )
        dataset.attrs["units"] = units
    segments = file.create_dataset(
        schema.SEGMENTS, shape=(0,), maxshape=(None,), chunks=(64,), dtype=schema.SEGMENT_DTYPE
    )
    segments.attrs["units"] = schema.SEGMENT_UNITS
    file.create_group(schema.RESULTS).attrs["NX_class"] = "NXcollection"


def _package_versions() -> dict[str, str]:
    return {
        "labgyro": labgyro.__version__,
        "h5py": h5py.version.version,
        "hdf5": h5py.version.hdf5_version,
        "numpy": np.__version__,
        "python": platform.python_version(),
    }


@atexit.register
def _abort_open_writers() -> None:
    """At interpreter exit, a run nobody closed is recorded as aborted."""
    for writer in list(_open_writers):
        # a writer that failed has already recorded its failure as the file's status
        with contextlib.suppress(RunWriteError):
            writer.close(RunStatus.ABORTED, "the program exited without closing the run")
