"""A writer in its own process, for the SIGKILL test: ``python writer_process.py FOLDER``.

Prints ``file PATH``, then writes three blocks (each synced to disk, then ``flushed N``),
waits for a line on stdin, writes two more, and waits again, to be killed.
"""

import sys
from pathlib import Path

import numpy as np

from drivers.interfaces import Block, Channel
from labgyro.storage.schema import Event, RunMetadata
from labgyro.storage.writer import RunWriter

RATE, BLOCK = 500.0, 2000
CHANNELS = (Channel("excitation", "V"), Channel("antinode", "m", 2e3, 0.1))


def block_values(k: int) -> np.ndarray:
    """The samples of block ``k``."""
    return np.random.default_rng([2024, k]).standard_normal((BLOCK, len(CHANNELS)))


def main(folder: Path) -> None:
    names, units = tuple(c.name for c in CHANNELS), tuple(c.unit for c in CHANNELS)
    run = RunWriter.create(folder, RunMetadata("kill-test", "simulated"), CHANNELS, RATE)
    print(f"file {run.path}", flush=True)
    for k in range(5):
        if k == 3:
            sys.stdin.readline()
        run.append_block(Block(k * BLOCK, RATE, names, units, block_values(k)))
        run.log_event(Event(float(k), "DAQ", f"block {k}"))
        run.sync()
        print(f"flushed {k + 1}", flush=True)
    sys.stdin.readline()


if __name__ == "__main__":
    main(Path(sys.argv[1]))
