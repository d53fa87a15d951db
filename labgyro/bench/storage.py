"""``labgyro bench storage``: run-file write throughput and the read of a slice of a long run.

Write: 4 channels in blocks of 2^18 samples through :class:`RunWriter` (thread, queue,
SWMR, a flush per block) for about 2 GB, against the target of 1e7 samples/s (a sample
is one value of one channel). Python heap memory (tracemalloc), with the queue drained,
after the first tenth of the blocks and after the last shows it stays constant; its
peak is bounded by the queue (8 blocks).

Read: a one-minute slice at 1 kHz from the middle of a 24-hour, 3-channel run file
(86.4e6 samples per channel, about 2 GB), against the target of 1 s, opening the file
included. The file is generated in big blocks in a temporary folder and deleted; with
less free disk than it needs, the run is scaled down and says so in the figure's name.
The slice is read just after the file was written, so from the page cache when the
machine has the memory for it.
"""

import shutil
import tempfile
import time
import tracemalloc
from collections.abc import Callable
from pathlib import Path

import numpy as np

from drivers.interfaces import Block, Channel
from labgyro.bench import BenchmarkResult, best_time
from labgyro.storage.reader import RunReader
from labgyro.storage.schema import RunMetadata
from labgyro.storage.writer import RunWriter

WRITE_TARGET = 1e7  # samples/s
READ_TARGET = 1.0  # s
DAY_S, SLICE_S, SLICE_RATE = 86_400.0, 60.0, 1000.0
_SPARE_BYTES = 1 << 30


def run(progress: Callable[[str], None] | None = None) -> list[BenchmarkResult]:
    """Both storage benchmarks in a temporary folder; ``progress`` is told each as it starts."""
    say = progress or (lambda name: None)
    with tempfile.TemporaryDirectory(prefix="labgyro-bench-") as folder:
        say("write throughput, 4 channels")
        results = write_throughput(Path(folder))
        say("one-minute slice of a 24-hour run")
        results += slice_read(Path(folder))
    return results


def write_throughput(
    folder: Path, channels: int = 4, block_rows: int = 1 << 18, total_bytes: float = 2e9
) -> list[BenchmarkResult]:
    """Samples/s written through RunWriter, and heap memory early and at the end, MB."""
    layout = tuple(Channel(f"ai{k}", "V") for k in range(channels))
    blocks = max(10, int(total_bytes / (8 * channels * block_rows)))
    blocks = min(blocks, _affordable_bytes(folder) // (8 * channels * block_rows))
    values = np.random.default_rng(0).standard_normal((block_rows, channels))
    tracemalloc.start()
    try:
        start = time.perf_counter()
        with _writer(folder, layout, SLICE_RATE, queue_items=8) as run:
            for k in range(blocks):
                run.append_block(_block(k * block_rows, layout, values))
                if k == blocks // 10:
                    run.sync()
                    early = tracemalloc.get_traced_memory()[0]
            run.sync()
            late = tracemalloc.get_traced_memory()[0]
        elapsed = time.perf_counter() - start
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    run.path.unlink()
    rate = blocks * block_rows * channels / elapsed
    label = f"write, {channels} channels, {blocks} blocks of {block_rows} samples"
    return [
        BenchmarkResult(label, rate, "samples/s", WRITE_TARGET, rate / WRITE_TARGET),
        BenchmarkResult("write: heap memory after a tenth of the blocks", early / 1e6, "MB"),
        BenchmarkResult("write: heap memory after the last block", late / 1e6, "MB"),
        BenchmarkResult("write: peak heap memory (queue of 8 blocks)", peak / 1e6, "MB"),
    ]


def slice_read(folder: Path, channels: int = 3) -> list[BenchmarkResult]:
    """Time to open a long run file and read one minute from its middle, s."""
    layout = tuple(Channel(f"probe{k}", "m", 2e3) for k in range(channels))
    rows_per_block = 1 << 21
    wanted = int(DAY_S * SLICE_RATE)
    affordable = _affordable_bytes(folder) // (8 * channels)
    total = min(wanted, affordable // rows_per_block * rows_per_block)
    values = np.random.default_rng(1).standard_normal((rows_per_block, channels))
    with _writer(folder, layout, SLICE_RATE, queue_items=4) as run:
        for start in range(0, total, rows_per_block):
            rows = min(rows_per_block, total - start)
            run.append_block(_block(start, layout, values[:rows]))
    hours = total / SLICE_RATE / 3600.0
    middle = total / SLICE_RATE / 2.0
    read = {}

    def open_and_read() -> None:
        with RunReader(run.path) as reader:
            read["block"] = reader.samples(middle, middle + SLICE_S)

    elapsed = best_time(open_and_read, repeat=3)
    run.path.unlink()
    if read["block"].n_samples != int(SLICE_S * SLICE_RATE):
        raise RuntimeError(f"the slice has {read['block'].n_samples} samples, not 60000")
    scaled = "" if total == wanted else f" (scaled down to {hours:.3g} h: disk space)"
    label = f"open + read 1 min at 1 kHz from a {hours:.3g} h, {channels}-channel run{scaled}"
    return [BenchmarkResult(label, elapsed, "s", READ_TARGET, READ_TARGET / elapsed)]


def _writer(folder: Path, layout: tuple[Channel, ...], rate: float, queue_items: int):
    metadata = RunMetadata("benchmark", "simulated")
    return RunWriter.create(folder, metadata, layout, rate, queue_items=queue_items)


def _block(start: int, layout: tuple[Channel, ...], values: np.ndarray) -> Block:
    names = tuple(channel.name for channel in layout)
    units = tuple(channel.unit for channel in layout)
    return Block(start, SLICE_RATE, names, units, values)


def _affordable_bytes(folder: Path) -> int:
    """Bytes a benchmark file may take, leaving 1 GiB free."""
    return max(0, shutil.disk_usage(folder).free - _SPARE_BYTES)
