"""The figures of a ``resonance-tracking`` run, described as panels (drawn by the GUI layer).

``rates``: the tracked frequency against table rate with the FM calibration, and the
rate read from it less the table's rate, with the target band (the larger of 2 deg/s and
1 % of the rate). ``loop``: every update against rig time: the drive frequency and the
natural-frequency estimate, the phase error with the lock band (locked updates marked),
and the anti-nodal amplitude against its set point.
"""

import math
from typing import Any

import numpy as np

from labgyro.analysis.fm_rate import FmCalibration
from labgyro.plots import Curve, Panel

#: Colours: measured points, the calibration, the band, the loop's lock marks.
POINT_COLOUR, LINE_COLOUR, BAND_COLOUR, LOCK_COLOUR = (
    (0, 0, 0),
    (210, 30, 30),
    (150, 150, 150),
    (20, 140, 60),
)
#: The rate target of the issue: the larger of 2 deg/s and 1 % of the rate.
RATE_TARGET_DEG_S, RATE_TARGET_FRACTION = 2.0, 0.01


def rate_panels(
    rows: list[dict[str, Any]], calibration: FmCalibration | None, source: str
) -> list[Panel]:
    """Tracked frequency against rate, and the rate read back less the table's."""
    locked = [row for row in rows if row["locked"]]
    degrees = np.degrees([row["rate"] for row in locked])
    frequencies = np.array([row["tracked_frequency_hz"] for row in locked])
    curves = [Curve(degrees, frequencies, "tracked frequency", POINT_COLOUR, symbol="o")]
    notes = [f"calibration: {source}"]
    if calibration is not None and degrees.size:
        span = np.linspace(min(degrees.min(), 0.0), degrees.max(), 200)
        curves.append(
            Curve(span, calibration.frequency(np.radians(span)), "FM calibration", LINE_COLOUR)
        )
        notes.append(f"tracked the {calibration.side} mode (sign of df/dRate)")
    first = Panel(
        curves,
        "Tracked mode frequency against table rate",
        "table rate",
        "deg/s",
        "frequency",
        "Hz",
        notes=notes,
        legend="top-right",
    )
    error = np.degrees([row["rate_estimate"] - row["rate"] for row in locked])
    cross = np.degrees([row["rate_cross_validated"] - row["rate"] for row in locked])
    span = np.linspace(degrees.min(), degrees.max(), 200) if degrees.size else np.zeros(0)
    band = np.maximum(RATE_TARGET_DEG_S, RATE_TARGET_FRACTION * np.abs(span))
    read = [
        Curve(degrees, error, "rate read - table rate", POINT_COLOUR, symbol="o"),
        _band(span, band, "target band"),
    ]
    if np.isfinite(cross).any():
        read.insert(
            1,
            Curve(
                degrees, cross, "read with the other rates' calibration", LINE_COLOUR, symbol="s"
            ),
        )
    second = Panel(
        read,
        "Rate read from the tracked frequency",
        "table rate",
        "deg/s",
        "error",
        "deg/s",
        notes=(f"calibration: {source}",),
    )
    return [first, second]


def loop_panels(updates: list[dict[str, Any]], settings: Any) -> list[Panel]:
    """The loop's updates against rig time: frequency, phase error, amplitude."""
    t = np.array([u["t_s"] for u in updates], dtype=float)
    locked = np.array([u["state"] == "locked" for u in updates], dtype=bool)
    frequency = Panel(
        [
            Curve(t, np.array([u["frequency_hz"] for u in updates]), "drive", POINT_COLOUR),
            Curve(
                t,
                np.array([u["natural_frequency_hz"] for u in updates]),
                "natural frequency (estimate)",
                LINE_COLOUR,
            ),
        ],
        "Drive frequency",
        "rig time",
        "s",
        "frequency",
        "Hz",
    )
    errors = np.degrees([u["phase_error_rad"] for u in updates])
    band = math.degrees(settings.lock_band_rad)
    edges = np.array([t.min(), t.max()]) if t.size else np.zeros(2)
    phase = Panel(
        [
            Curve(t, errors, "phase error", POINT_COLOUR),
            Curve(t[locked], errors[locked], "locked", LOCK_COLOUR, symbol="o"),
            _band(edges, np.full(2, band), "lock band"),
        ],
        "Phase error",
        "rig time",
        "s",
        "phase error",
        "deg",
    )
    relative = 100.0 * np.array([u["amplitude_relative_error"] for u in updates])
    amplitude = Panel(
        [
            Curve(t, relative, "anti-nodal amplitude - set point", POINT_COLOUR),
            Curve(edges, np.zeros(2), "set point", BAND_COLOUR),
        ],
        "Amplitude",
        "rig time",
        "s",
        "relative to the set point",
        "%",
        notes=(f"set point {settings.set_point:.4g} (peak)",),
    )
    return [frequency, phase, amplitude]


def _band(x: np.ndarray, half_width: np.ndarray, label: str) -> Curve:
    """+-``half_width`` about 0 along ``x`` as one curve: out along the upper edge, down at
    the end, back along the lower one (one legend entry; the figures draw no gaps)."""
    return Curve(
        np.concatenate([x, x[::-1]]),
        np.concatenate([half_width, -half_width[::-1]]),
        label,
        BAND_COLOUR,
    )
