"""A resonance-tracking loop's updates on their way to the GUI thread (no Qt here).

The rig worker sets the run's ``RunControl.on_record`` to :func:`forward`: each ``loop``
record the protocol logs becomes a :class:`LoopUpdate` report in the worker's queue,
which the window hands to its :class:`~labgyro.gui.loop_view.LoopView`.
"""

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any


@dataclass(frozen=True)
class LoopUpdate:
    """A report for the GUI thread: one loop update (the ``loop`` record's contents)."""

    record: dict[str, Any]


def forward(record: dict[str, Any], put: Callable[[LoopUpdate], None]) -> None:
    """``RunControl.on_record``'s work: a loop update goes to ``put``; other records do not."""
    update = record.get("loop")
    if isinstance(update, dict):
        put(LoopUpdate(update))
