"""Counting what a program tries: each operation in ``with tally("what"):``, one JSON line out.

A failed operation (any exception, or an ``assert`` on what nidaqmx-python's
documentation says it returns) is recorded with its message and the program goes on, so
one run reports every operation. ``tally.raises(...)`` is an operation that must raise
the library's error with the given DAQmx status code. ``tally.report(**measured)``
prints ``{"tried": N, "failed": [...], "measured": {...}}`` as the last line on stdout.
"""

import contextlib
import json
import sys


class Tally:
    """Operations tried, failures with their reasons, values measured on the way."""

    def __init__(self) -> None:
        self.tried = 0
        self.failed: list[str] = []
        self.measured: dict[str, object] = {}

    @contextlib.contextmanager
    def __call__(self, what: str):
        self.tried += 1
        try:
            yield
        except Exception as error:
            first = str(error).splitlines()[0] if str(error) else ""
            self.failed.append(f"{what}: {type(error).__name__}: {first}")

    @contextlib.contextmanager
    def raises(self, what: str, error_class: type, code: int):
        """An operation that must raise ``error_class`` with DAQmx status ``code``."""
        self.tried += 1
        try:
            yield
        except error_class as error:
            if getattr(error, "error_code", None) != code:
                self.failed.append(f"{what}: status {error.error_code}, expected {code}")
        except Exception as error:
            self.failed.append(f"{what}: {type(error).__name__} instead of {error_class.__name__}")
        else:
            self.failed.append(f"{what}: no error, expected {code}")

    def report(self, **measured: object) -> None:
        """Print the one JSON line the test reads."""
        self.measured.update(measured)
        document = {"tried": self.tried, "failed": self.failed, "measured": self.measured}
        print(json.dumps(document), flush=True)
        sys.stdout.flush()
