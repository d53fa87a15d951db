"""ReplayDAQ serves a stored run through the DAQ interface; analyses agree live and replayed."""

import itertools

import numpy as np
import pytest
from scipy import signal

from drivers.interfaces import DAQ, Block, InstrumentTimeout, InterlockError
from labgyro.analysis.spectra import cross_spectrum
from labgyro.storage.analyses import analyze_run
from labgyro.storage.reader import RunReader
from labgyro.storage.replay import EndOfReplay, ReplayDAQ
from labgyro.storage.writer import RunWriter


def read_all(daq: ReplayDAQ) -> list[Block]:
    blocks = []
    while True:
        try:
            blocks.append(daq.read_block())
        except EndOfReplay:
            return blocks


def test_replay_is_a_daq_with_the_stored_channels_and_gap_free_blocks(written_run, parts):
    daq = ReplayDAQ(written_run.path, block_samples=3000)
    assert isinstance(daq, DAQ)
    assert daq.channels == parts.CHANNELS and daq.rate == parts.RATE
    daq.start()
    blocks = read_all(daq)
    assert [block.n_samples for block in blocks] == [3000, 3000, 1000]
    assert [block.start_index for block in blocks] == [0, 3000, 6000]
    assert all(a.next_index == b.start_index for a, b in itertools.pairwise(blocks))
    assert [block.t0 for block in blocks] == [0.0, 3.0, 6.0]
    replayed = np.concatenate([block.data for block in blocks])
    assert replayed.tobytes() == written_run.data.tobytes()
    with pytest.raises(EndOfReplay, match="all 7000 samples have been replayed"):
        daq.read_block()
    daq.start()  # again from the beginning
    assert daq.read_block().data.tobytes() == written_run.data[:3000].tobytes()
    daq.safe_state()
    with pytest.raises(InterlockError, match="not started"):
        daq.read_block()
    daq.close()


def test_a_run_that_started_later_replays_from_index_zero(tmp_path, parts):
    given = parts.blocks([500], start_index=10_000)
    with RunWriter.create(
        tmp_path, parts.metadata(), parts.CHANNELS, parts.RATE, start_index=10_000
    ) as run:
        run.append_block(given[0])
    daq = ReplayDAQ(run.path, block_samples=200)
    daq.start()
    blocks = read_all(daq)
    daq.close()
    assert [block.start_index for block in blocks] == [0, 200, 400]
    assert np.concatenate([b.data for b in blocks]).tobytes() == given[0].data.tobytes()


class FakeTime:
    """A clock that only moves when slept on."""

    def __init__(self) -> None:
        self.now, self.sleeps = 100.0, []

    def clock(self) -> float:
        return self.now

    def sleep(self, seconds: float) -> None:
        self.sleeps.append(seconds)
        self.now += seconds


def test_real_time_replay_waits_for_each_block_scaled_by_the_speed(written_run):
    time = FakeTime()
    daq = ReplayDAQ(
        written_run.path, block_samples=500, speed=4.0, clock=time.clock, sleep=time.sleep
    )
    daq.start()
    blocks = read_all(daq)
    daq.close()
    # 500 samples at 1 kHz is 0.5 s of data, due every 0.125 s at four times real time
    assert len(blocks) == 14
    assert time.sleeps == pytest.approx([0.125] * 14)
    assert time.now == pytest.approx(100.0 + 7.0 / 4.0)


def test_real_time_replay_times_out_like_a_daq_and_then_continues(written_run):
    time = FakeTime()
    daq = ReplayDAQ(
        written_run.path, block_samples=1000, speed=1.0, clock=time.clock, sleep=time.sleep
    )
    daq.start()
    with pytest.raises(InstrumentTimeout, match=r"due in 1 s, after the timeout of 0\.25 s"):
        daq.read_block(timeout=0.25)
    assert time.sleeps == [0.25]
    block = daq.read_block(timeout=5.0)
    assert block.start_index == 0 and time.sleeps == pytest.approx([0.25, 0.75])
    daq.close()


def test_as_fast_as_possible_never_sleeps(written_run):
    time = FakeTime()
    daq = ReplayDAQ(written_run.path, block_samples=100, clock=time.clock, sleep=time.sleep)
    daq.start()
    assert len(read_all(daq)) == 70 and time.sleeps == []
    daq.close()


def test_the_analysis_of_a_replayed_run_is_the_live_analysis(tmp_path, parts):
    """Excitation and resonator response in blocks: analysed as written, replayed, and stored."""
    rate, count = parts.RATE, 70_000
    rng = np.random.default_rng(3)
    excitation = rng.standard_normal(count)
    b, a = signal.iirpeak(62.0, 40.0, fs=rate)  # a resonator at 62 Hz
    response = signal.lfilter(b, a, excitation) + 0.01 * rng.standard_normal(count)
    columns = np.column_stack([excitation, response, -response])
    sizes = [1000, 777, 5000, 223] * 9 + [count - 7000 * 9]
    starts = np.cumsum([0, *sizes[:-1]])
    live_blocks = [
        Block(int(start), rate, parts.NAMES, parts.UNITS, columns[start : start + size])
        for start, size in zip(starts, sizes, strict=True)
    ]
    settings = {"segment_samples": 2048, "band_hz": [20.0, 200.0], "filter_order": 3}
    with RunWriter.create(tmp_path, parts.metadata(), parts.CHANNELS, rate) as run:
        for block in live_blocks:
            run.append_block(block)

    def analyse(data: np.ndarray):
        return cross_spectrum(
            data[:, 0],
            data[:, 1],
            rate,
            segment_samples=2048,
            band_hz=(20.0, 200.0),
            filter_order=3,
        )

    live = analyse(np.concatenate([block.data for block in live_blocks]))
    assert abs(live.peak_frequency_hz - 62.0) <= live.resolution_hz

    daq = ReplayDAQ(run.path, block_samples=4096)
    daq.start()
    again = analyse(np.concatenate([block.data for block in read_all(daq)]))
    daq.close()
    np.testing.assert_array_equal(again.magnitude, live.magnitude)
    assert again.peak_frequency_hz == live.peak_frequency_hz

    done = analyze_run(run.path, "cross-spectrum", settings)
    with RunReader(run.path) as reader:
        stored = reader.results()[done.stored_as]
    arrays = stored.result.arrays
    np.testing.assert_array_equal(arrays["magnitude"].values, live.magnitude)
    np.testing.assert_array_equal(arrays["frequency_hz"].values, live.frequency_hz)
    assert arrays["peak_frequency_hz"].values == live.peak_frequency_hz
    assert arrays["magnitude"].unit == "V*m/Hz"
    assert stored.parameters == {**settings, "excitation_channel": None, "response_channel": None}
