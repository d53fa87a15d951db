"""The acquisition pump: every block to every subscriber, in order, whoever else waits."""

import re
import threading
import time

import h5py
import numpy as np
import pytest

from drivers.interfaces import Block, Channel, DataLossError, InstrumentTimeout
from labgyro.acquisition import Acquisition
from labgyro.storage.schema import RunMetadata, RunStatus
from labgyro.storage.writer import RunWriter, WriterBehindError

CHANNELS = (Channel("a", "V"), Channel("b", "V"))
RATE = 1000.0
BLOCK = 10


class CountingDAQ:
    """Blocks whose values are their sample indices; ``delay`` s of wall time per block."""

    name = "counting DAQ"
    channels = CHANNELS
    rate = RATE

    def __init__(self, delay: float = 0.0, fail_at: int | None = None, skip_at: int | None = None):
        self.delay, self.fail_at, self.skip_at = delay, fail_at, skip_at
        self.index = 0
        self.reads = 0
        self.stopped = False

    def start(self) -> None:
        self.index = 0

    def read_block(self, timeout=None) -> Block:
        time.sleep(self.delay)
        self.reads += 1
        if self.fail_at is not None and self.index >= self.fail_at:
            raise DataLossError(self.name, "read_block", "overflow", "raise the buffer")
        if self.skip_at is not None and self.index == self.skip_at:
            self.index += BLOCK
        values = np.arange(self.index, self.index + BLOCK, dtype=float)
        block = Block(self.index, RATE, ("a", "b"), ("V", "V"), np.column_stack([values, -values]))
        self.index += BLOCK
        return block

    def stop(self) -> None:
        self.stopped = True


def test_a_waiter_that_never_looks_loses_no_sample_and_the_subscribers_see_every_block():
    daq = CountingDAQ(delay=0.001)
    pump = Acquisition(daq)
    seen: list[int] = []
    pump.subscribe(lambda block: seen.append(block.start_index))
    pump.start()
    time.sleep(0.3)  # a prompt: nobody waits on the pump meanwhile
    pump.wait_until(pump.next_index + 50)
    pump.stop()
    assert seen == list(range(0, len(seen) * BLOCK, BLOCK))
    assert pump.stats.samples == len(seen) * BLOCK >= 100
    assert daq.stopped


def test_on_virtual_time_the_pump_reads_only_as_far_as_it_is_asked():
    daq = CountingDAQ()
    asked: list[int] = []
    pump = Acquisition(daq, demand=asked.append)
    pump.start()
    time.sleep(0.05)
    assert daq.reads == 0
    pump.wait_until(35)
    time.sleep(0.05)
    assert pump.next_index == 40 and daq.reads == 4  # whole blocks, none beyond
    assert asked == [35]
    pump.stop()


def test_on_virtual_time_the_pump_waits_while_its_throttle_says_a_subscriber_is_behind():
    room = threading.Event()
    asked: list[float] = []

    def throttle(timeout):
        asked.append(timeout)
        return room.wait(timeout)

    daq = CountingDAQ()
    pump = Acquisition(daq, demand=lambda index: None, throttle=throttle)
    pump.start()
    pump.demand(50)
    time.sleep(0.2)
    assert daq.reads == 0 and len(asked) >= 2  # asked again after each timeout
    room.set()
    pump.wait_until(50)
    pump.stop()
    assert pump.next_index == 50 and daq.reads == 5


def test_a_free_running_pump_never_asks_its_throttle():
    def throttle(timeout):
        raise AssertionError("a free-running pump asked its throttle")

    pump = Acquisition(CountingDAQ(delay=0.001), throttle=throttle)
    pump.start()
    pump.wait_until(50)
    pump.stop()
    assert pump.failure is None and pump.next_index >= 50


def test_collect_keeps_exactly_the_asked_samples():
    pump = Acquisition(CountingDAQ(), demand=lambda index: None)
    pump.start()
    pump.wait_until(15)
    start, kept = pump.collect(34)
    pump.wait_until(start + 34)
    data = kept()
    pump.stop()
    assert start >= 15  # at or after what was already handed on
    np.testing.assert_array_equal(data[:, 0], np.arange(start, start + 34))


@pytest.mark.parametrize("seed", range(40))
def test_on_a_free_running_card_collect_never_misses_the_first_block(seed):
    """A race, tried as one: the keeper subscribes while the pump hands blocks on, at a
    seeded random moment; what it keeps starts at its first index and has no gap."""
    rng = np.random.default_rng(seed)
    pump = Acquisition(CountingDAQ(delay=0.0002))
    pump.start()
    try:
        for _ in range(20):
            time.sleep(rng.uniform(0.0, 0.002))
            samples = int(rng.integers(1, 60))
            start, kept = pump.collect(samples)
            pump.wait_until(start + samples)
            np.testing.assert_array_equal(kept()[:, 0], np.arange(start, start + samples))
    finally:
        pump.stop()


def test_a_kept_array_shorter_than_asked_is_an_error_naming_the_gap():
    pump = Acquisition(CountingDAQ(delay=0.0005))
    pump.start()
    start, kept = pump.collect(10_000)
    pump.wait_until(start + 50)
    pump.stop()
    seen = pump.next_index - start
    message = f"kept {seen} of the samples [{start}, {start + 10_000}) asked for: samples "
    with pytest.raises(DataLossError, match=re.escape(f"{message}{start + seen} to 10000")):
        kept()


class StallingDAQ(CountingDAQ):
    """A card that gives three blocks, then waits in its fourth read until ``let_go``;
    ``fail`` makes that read fail then (a buffer overflowing as the pump stops)."""

    def __init__(self, fail: bool) -> None:
        super().__init__()
        self.fail = fail
        self.waiting, self.let_go = threading.Event(), threading.Event()

    def read_block(self, timeout=None) -> Block:
        if self.reads >= 3:
            self.waiting.set()
            self.let_go.wait()
            if self.fail:
                raise DataLossError(self.name, "read_block", "the buffer overflowed", "raise it")
        return super().read_block(timeout)


def test_a_pump_failure_while_stopping_is_raised_by_stop_not_dropped():
    daq = StallingDAQ(fail=True)
    pump = Acquisition(daq, release=daq.let_go.set)  # stopping ends the read in progress
    pump.start()
    assert daq.waiting.wait(5.0)
    with pytest.raises(DataLossError, match="overflowed"):
        pump.stop()
    assert daq.stopped


def test_stop_waits_a_bounded_time_and_says_what_it_waited_for(monkeypatch):
    monkeypatch.setattr("labgyro.acquisition.STOP_TIMEOUT_S", 0.2)
    daq = StallingDAQ(fail=False)  # nothing lets its fourth read go: a wedged driver
    pump = Acquisition(daq)
    pump.start()
    assert daq.waiting.wait(5.0)
    with pytest.raises(InstrumentTimeout, match=r"did not stop within 0\.2 s.*waiting for a block"):
        pump.stop()
    assert daq.stopped  # the DAQ is told to stop all the same
    daq.let_go.set()


def test_the_daqs_failure_reaches_the_waiter_and_the_daq_still_stops():
    daq = CountingDAQ(fail_at=30)
    pump = Acquisition(daq)
    pump.start()
    with pytest.raises(DataLossError, match="overflow"):
        pump.wait_until(10_000)
    assert pump.stats.overflows == 1 and pump.stats.samples == 30
    pump.stop()
    assert daq.stopped


def test_a_gap_between_blocks_is_a_data_loss_not_silence():
    pump = Acquisition(CountingDAQ(skip_at=20))
    pump.start()
    with pytest.raises(DataLossError, match="expected 20"):
        pump.wait_until(10_000)
    assert pump.stats.gaps == 1 and pump.stats.samples == 20
    pump.stop()


def test_a_waiters_check_runs_while_it_waits():
    calls = []

    def check():
        calls.append(1)
        if len(calls) > 2:
            raise KeyboardInterrupt

    stalled = Acquisition(CountingDAQ(delay=0.2))
    stalled.start()
    with pytest.raises(KeyboardInterrupt):
        stalled.wait_until(10_000, check)
    stalled.stop()


def _writer(tmp_path, budget: int) -> RunWriter:
    metadata = RunMetadata(protocol="test", backend="simulated")
    return RunWriter.create(tmp_path, metadata, CHANNELS, RATE, memory_budget=budget)


def test_a_writer_behind_its_memory_budget_refuses_the_block_and_keeps_what_it_wrote(
    tmp_path, monkeypatch
):
    disk = threading.Event()
    writer = _writer(tmp_path, budget=3 * BLOCK * 2 * 8)  # three blocks of two float64 channels
    write = writer._write_block

    def slow_disk(data):
        disk.wait()
        write(data)

    monkeypatch.setattr(writer, "_write_block", slow_disk)
    daq = CountingDAQ()
    daq.start()
    appended = 0
    with pytest.raises(WriterBehindError, match=r"memory budget of 0\.5 KiB"):
        for _ in range(10):
            writer.append_block(daq.read_block())  # never blocks: queues or refuses
            appended += 1
    assert appended == 3
    disk.set()
    writer.close(RunStatus.FAILED, "the writer fell behind")
    with h5py.File(writer.path, "r") as file:  # a reader that is not labgyro's
        samples = file["samples/data"][:]
    np.testing.assert_array_equal(samples[:, 0], np.arange(3 * BLOCK))
