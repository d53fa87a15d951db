"""A progress bar on stderr for long commands (drawn only when stderr is a terminal)."""

import sys
import time
from typing import TextIO


class ProgressBar:
    """``label [#####.....]  45%  3.1 s``, redrawn in place at most ten times a second."""

    def __init__(self, label: str, *, stream: TextIO | None = None, width: int = 30) -> None:
        self.label, self.width = label, width
        self.stream = stream or sys.stderr
        self.enabled = self.stream.isatty()
        self.started = time.monotonic()
        self._last_draw = 0.0

    def update(self, done: float, total: float) -> None:
        """Show ``done`` of ``total``."""
        now = time.monotonic()
        if not self.enabled or (now - self._last_draw < 0.1 and done < total):
            return
        self._last_draw = now
        fraction = min(max(done / total, 0.0), 1.0) if total else 1.0
        filled = round(fraction * self.width)
        bar = "#" * filled + "." * (self.width - filled)
        elapsed = now - self.started
        self.stream.write(f"\r{self.label} [{bar}] {100 * fraction:5.1f}%  {elapsed:6.1f} s")
        if done >= total:
            self.stream.write("\n")
        self.stream.flush()
