"""``resonance-tracking``: a closed loop holds the drive on a mode; the rate from its frequency.

Beyond the thesis. Open loop, the drive stays at the stationary resonance while the
Coriolis split carries both modes away from it (Figure 5.9, ``rate-linearity``); gyro
laboratories lock the drive to one mode instead: a phase loop keeps the drive at the
mode's resonance, an amplitude loop holds its vibration, and the mode's frequency, which
moves nearly linearly with rate, is the readout (frequency-modulated, FM).

At each table rate: jog and settle, then the loop (:mod:`protocols.tracking_loop`): it
locks, holds ``hold_updates`` updates as a ``tracking`` segment and records every update
(a ``loop`` record of the event log). The defaults (1 s updates, 8-cycle windows, PI
gains 0.5 and 0.4 per update in units of the mode's half-bandwidth zeta f and of nepers)
are derived for the rig's Q of about 100 in ``manuals/theory.md`` from the sampled
model of :mod:`labgyro.analysis.loop_model`; ``damping_ratio`` is the loop's model of
the ring and should be the ring's (a ring-down measures it).

The analysis reads the stored samples again: each held window is demodulated from the
run file (the live records are the loop's view; the result does not depend on them),
the tracked frequency is the mean natural-frequency estimate over the hold, the
amplitude error the mean anti-nodal amplitude against the set point. The rate estimate
inverts the FM calibration (:mod:`labgyro.analysis.fm_rate`) fitted to this run's own
locked rates (``calibration=run``: the estimate at a calibration rate then only shows
the fit's residual; ``rate_estimate_cross_validated_deg_s`` reads each rate with the
calibration of the others), or stored by an earlier run (``calibration=FILE``, that
run file's result). Which mode was tracked is read from the sign of df/dRate.
"""

import math
from pathlib import Path
from typing import Any

import numpy as np

from labgyro.analysis.amplitude import linearity
from labgyro.analysis.fm_rate import FmCalibration, cross_validated_rates, fm_calibration
from labgyro.analysis.phase_lock import (
    Gains,
    natural_frequency,
    phase_error,
    travelling_wave,
    window_response,
)
from labgyro.errors import InputError
from labgyro.storage.reader import RunReader
from labgyro.storage.results import AnalysisResult, ResultArray
from protocols.base import Protocol, ProtocolResult
from protocols.parameters import NATURAL_FREQUENCY, Parameter, table_rates
from protocols.segments import column, protocol_records, read_segments
from protocols.steps import Jog, PrepareTable, SafeState, Shake, Sine, StopTable
from protocols.tracking_figures import loop_panels, rate_panels
from protocols.tracking_loop import MODES, LoopSettings, Track

#: The name of this protocol's stored results (what ``calibration=FILE`` reads).
RESULT_NAME = "resonance-tracking"
#: The word for a calibration from the run's own rates.
OWN_RATES = "run"


class ResonanceTracking(Protocol):
    """Phase and amplitude loops lock the drive to a mode at each rate; FM rate readout."""

    name = "resonance-tracking"
    title = (
        "Closed-loop drive: lock to a mode, hold its amplitude, read the rate (beyond the thesis)"
    )
    description = (
        "At each table rate a phase loop holds the drive at the tracked mode's resonance and "
        "an amplitude loop the anti-nodal amplitude; the rate is read from the mode's frequency"
    )
    parameters = (
        table_rates((0.0, 90.0, 180.0, 360.0), "table rates, one lock and hold each"),
        Parameter(
            "drive_frequency",
            "frequency",
            10.4,
            "where the loop starts (the stationary resonance)",
            "Hz",
            0.01,
            1000.0,
            measured=NATURAL_FREQUENCY,
        ),
        Parameter("amplitude", "voltage", 0.2, "start drive, peak-to-peak", "V", 0.001, 10.0),
        Parameter(
            "set_point", "length", 10e-6, "anti-nodal amplitude held (peak)", "um", 1e-9, 1e-2
        ),
        Parameter(
            "mode",
            "choice",
            "lower",
            "the wave tracked: antinode + j node (lower at positive rates), - j node "
            "(upper), or the anti-nodal probe alone",
            choices=tuple(MODES),
        ),
        Parameter(
            "resonance_phase",
            "angle",
            -math.pi / 2.0,
            "the tracked response's phase at resonance, against the excitation",
            "deg",
            -math.pi,
            math.pi,
        ),
        Parameter(
            "damping_ratio",
            "dimensionless",
            0.005,
            "the loop's model of the ring (its half-bandwidth zeta f): the ring's",
            "",
            1e-4,
            0.5,
        ),
        Parameter("update_interval", "time", 1.0, "time between loop updates", "s", 0.05, 60.0),
        Parameter(
            "window_cycles", "integer", 8, "drive cycles demodulated per update", "", 2, 10_000
        ),
        Parameter("phase_kp", "dimensionless", 0.5, "phase loop, proportional gain", "", 0.0, 10.0),
        Parameter("phase_ki", "dimensionless", 0.4, "phase loop, integral gain", "", 1e-4, 10.0),
        Parameter(
            "amplitude_kp", "dimensionless", 0.5, "amplitude loop, proportional", "", 0.0, 10.0
        ),
        Parameter("amplitude_ki", "dimensionless", 0.4, "amplitude loop, integral", "", 1e-4, 10.0),
        Parameter(
            "lock_band", "angle", math.radians(1.0), "phase error band of lock", "deg", 1e-6, 1.5
        ),
        Parameter("lock_updates", "integer", 5, "updates within the band that lock", "", 1, 10_000),
        Parameter(
            "amplitude_band",
            "dimensionless",
            0.01,
            "the amplitude's band: settled within it (and locked), the hold starts",
            "%",
            1e-6,
            1.0,
        ),
        Parameter(
            "lock_timeout",
            "time",
            60.0,
            "rig time allowed to lock (and to lock again)",
            "s",
            1.0,
            3600.0,
        ),
        Parameter(
            "hold_updates", "integer", 20, "locked updates recorded per rate", "", 1, 100_000
        ),
        Parameter(
            "frequency_span",
            "frequency",
            1.5,
            "the loop's frequency range: start +-",
            "Hz",
            0.001,
            100.0,
        ),
        Parameter(
            "amplitude_min", "voltage", 0.01, "lowest amplitude commanded", "V", 0.0001, 10.0
        ),
        Parameter("amplitude_max", "voltage", 5.0, "highest amplitude commanded", "V", 0.001, 10.0),
        Parameter("settle", "time", 2.0, "wait after reaching each rate", "s", 0.0, 600.0),
        Parameter(
            "shaker_level", "voltage", 0.0, "shaker white noise while tracking, RMS", "V", 0.0, 10.0
        ),
        Parameter("require_lock", "boolean", True, "a rate without lock fails the run"),
        Parameter(
            "calibration",
            "text",
            OWN_RATES,
            "the rate's FM calibration: 'run' (this run's rates) or an earlier run file",
        ),
        Parameter("antinode_probe", "text", "antinode", "channel of the anti-nodal probe"),
        Parameter("node_probe", "text", "node", "channel of the nodal probe"),
    )

    def required_channels(self, values: dict[str, Any]) -> tuple[str, ...]:
        return (values["antinode_probe"], values["node_probe"], "excitation")

    def plan(self, values: dict[str, Any]) -> list:
        settings = loop_settings(values)
        if values["calibration"] != OWN_RATES:
            stored_calibration(Path(values["calibration"]), values["mode"])  # refused early
        start = (values["drive_frequency"], values["amplitude"])
        low, high = settings.amplitude_bounds
        if not low <= values["amplitude"] <= high:
            raise InputError(
                f"start amplitude {values['amplitude']:g} V is outside the loop's bounds "
                f"{low:g} to {high:g} V (amplitude_min, amplitude_max)"
            )
        steps: list = [PrepareTable(), Sine(*start)]
        if values["shaker_level"] > 0.0:
            steps.append(Shake(values["shaker_level"]))
        previous = 0.0
        for rate in values["rates"]:
            steps += [Jog(rate, values["settle"], previous), Track(rate, settings, start)]
            previous = rate
        if values["shaker_level"] > 0.0:
            steps.append(Shake(0.0))
        return [*steps, StopTable(previous), SafeState()]

    def analyze(self, reader: RunReader, values: dict[str, Any]) -> ProtocolResult:
        settings = loop_settings(values)
        updates = [record["loop"] for record in protocol_records(reader, "loop")]
        tracked = [record["tracked"] for record in protocol_records(reader, "tracked")]
        if not tracked:
            raise InputError(f"{reader.path} holds no tracked rate")
        holds = {segment.stop: segment for segment in read_segments(reader, "tracking")}
        rows = [_rate_row(reader, settings, t, holds.get(t["hold"][1]), updates) for t in tracked]
        calibration, source = self._calibration(rows, values)
        self._read_rates(rows, calibration)
        summary = _summary(rows, calibration, source, settings, values)
        arrays = _arrays(
            rows, updates, calibration, reader.units[column(reader, settings.antinode)]
        )
        lines = _lines(rows, summary, settings)
        figures = {
            "rates": rate_panels(rows, calibration, source),
            "loop": loop_panels(updates, settings),
        }
        return ProtocolResult(summary, arrays, figures, tuple(lines))

    @staticmethod
    def _calibration(rows: list[dict], values: dict[str, Any]) -> tuple[FmCalibration | None, str]:
        if values["calibration"] != OWN_RATES:
            path = Path(values["calibration"])
            return stored_calibration(path, values["mode"]), f"stored: {path}"
        locked = [row for row in rows if row["locked"]]
        rates = np.array([row["rate"] for row in locked])
        if np.unique(rates).size < 2:
            return None, "none (fewer than 2 locked rates)"
        frequencies = [row["tracked_frequency_hz"] for row in locked]
        return fm_calibration(rates, frequencies), "run (this run's locked rates)"

    @staticmethod
    def _read_rates(rows: list[dict], calibration: FmCalibration | None) -> None:
        locked = [row for row in rows if row["locked"]]
        for row in rows:
            read = calibration is not None and row["locked"]
            row["rate_estimate"] = (
                calibration.rate(row["tracked_frequency_hz"]) if read else math.nan
            )
            row["rate_cross_validated"] = math.nan
        if len(locked) >= 3:
            rates = [row["rate"] for row in locked]
            frequencies = [row["tracked_frequency_hz"] for row in locked]
            for row, rate in zip(locked, cross_validated_rates(rates, frequencies), strict=True):
                row["rate_cross_validated"] = float(rate)


def loop_settings(values: dict[str, Any]) -> LoopSettings:
    """The loop's settings from the protocol's values (InputError for empty bounds)."""
    start, span = values["drive_frequency"], values["frequency_span"]
    if span >= start:
        raise InputError(
            f"frequency_span {span:g} Hz must be below the start frequency {start:g} Hz"
        )
    if not values["amplitude_min"] < values["amplitude_max"]:
        raise InputError(
            f"amplitude_min {values['amplitude_min']:g} V must be below amplitude_max "
            f"{values['amplitude_max']:g} V"
        )
    return LoopSettings(
        mode=values["mode"],
        resonance_phase_rad=values["resonance_phase"],
        set_point=values["set_point"],
        damping_ratio=values["damping_ratio"],
        interval_s=values["update_interval"],
        window_cycles=values["window_cycles"],
        phase_gains=Gains(values["phase_kp"], values["phase_ki"]),
        amplitude_gains=Gains(values["amplitude_kp"], values["amplitude_ki"]),
        lock_band_rad=values["lock_band"],
        lock_updates=values["lock_updates"],
        amplitude_band=values["amplitude_band"],
        lock_timeout_s=values["lock_timeout"],
        hold_updates=values["hold_updates"],
        frequency_bounds=(start - span, start + span),
        amplitude_bounds=(values["amplitude_min"], values["amplitude_max"]),
        antinode=values["antinode_probe"],
        node=values["node_probe"],
        require_lock=values["require_lock"],
    )


def stored_calibration(path: Path, mode: str) -> FmCalibration:
    """The FM calibration an earlier resonance-tracking run stored (its newest result).

    InputError when the file is not such a run, holds no calibration, or tracked another mode.
    """
    try:
        with RunReader(path) as reader:
            results = reader.results()
    except (OSError, InputError) as failure:
        raise InputError(f"calibration file {path}: {failure}") from None
    stored = [r for r in results.values() if r.analysis == RESULT_NAME]
    if not stored:
        raise InputError(f"calibration file {path} holds no {RESULT_NAME} result")
    newest = max(stored, key=lambda result: result.name)
    arrays = newest.result.arrays
    if "calibration_coefficients" not in arrays:
        raise InputError(
            f"calibration file {path}: its result holds no calibration (too few rates)"
        )
    if newest.parameters.get("mode") != mode:
        raise InputError(
            f"calibration file {path} tracked the {newest.parameters.get('mode')} mode; this "
            f"run tracks the {mode} mode"
        )
    c0, c1, c2 = (float(c) for c in arrays["calibration_coefficients"].values)
    rates = np.asarray(arrays["rates_rad_s"].values, dtype=float)
    return FmCalibration((c0, c1, c2), np.zeros(0), rates)


def _rate_row(
    reader: RunReader,
    settings: LoopSettings,
    tracked: dict[str, Any],
    hold: Any,
    updates: list[dict[str, Any]],
) -> dict[str, Any]:
    """One rate's result, its hold's windows demodulated again from the stored samples."""
    rate = tracked["rate"]
    mine = [u for u in updates if tracked["started"] < u["index"] <= tracked["ended"]]
    row: dict[str, Any] = {
        "rate": rate,
        "locked": hold is not None and tracked["locked"],
        "losses": tracked["losses"],
        "updates": len(mine),
        "lock_time_s": math.nan,
    }
    first_lock = next((u for u in mine if u["state"] == "locked"), None)
    if first_lock is not None:
        row["lock_time_s"] = first_lock["t_s"] - tracked["started"] / reader.rate
    held = [] if hold is None else [u for u in mine if hold.start < u["index"] <= hold.stop]
    if not held:
        row.update(
            tracked_frequency_hz=math.nan,
            tracked_frequency_spread_hz=math.nan,
            drive_frequency_hz=math.nan,
            amplitude=math.nan,
            amplitude_relative_error=math.nan,
            phase_error_rms_rad=math.nan,
            command_amplitude_vpp=math.nan,
        )
        return row
    columns = [column(reader, settings.antinode), column(reader, settings.node)]
    excitation = column(reader, "excitation")
    estimates, amplitudes, errors = [], [], []
    for update in held:
        data = reader.samples_at(update["index"] - update["window"], update["index"]).data
        response = window_response(data[:, columns], data[:, excitation], reader.rate)
        antinode, node = response.responses
        error = phase_error(
            travelling_wave(antinode, node, settings.sign), settings.resonance_phase_rad
        )
        frequency = response.reference.frequency_hz
        estimates.append(natural_frequency(frequency, error, settings.damping_ratio))
        amplitudes.append(float(response.amplitudes[0]))
        errors.append(error)
    amplitude = float(np.mean(amplitudes))
    row.update(
        tracked_frequency_hz=float(np.mean(estimates)),
        tracked_frequency_spread_hz=float(np.std(estimates)),
        drive_frequency_hz=float(np.mean([u["frequency_hz"] for u in held])),
        amplitude=amplitude,
        amplitude_relative_error=amplitude / settings.set_point - 1.0,
        phase_error_rms_rad=float(np.sqrt(np.mean(np.square(errors)))),
        command_amplitude_vpp=float(np.mean([u["amplitude_vpp"] for u in held])),
    )
    return row


def _summary(
    rows: list[dict],
    calibration: FmCalibration | None,
    source: str,
    settings: LoopSettings,
    values: dict[str, Any],
) -> dict[str, Any]:
    locked = [row for row in rows if row["locked"]]
    degrees = np.degrees([row["rate"] for row in locked])
    frequencies = [row["tracked_frequency_hz"] for row in locked]
    line = None
    if np.unique(degrees).size >= 2 and degrees.size >= 3:
        fit = linearity(degrees, frequencies)
        line = {
            "slope_hz_per_deg_s": fit.slope,
            "intercept_hz": fit.intercept,
            "nonlinearity_percent": fit.nonlinearity_percent,
            "r_squared": fit.r_squared,
        }
    calibration_summary = {"source": source}
    if calibration is not None:
        c0, c1, c2 = calibration.coefficients
        per_deg = math.pi / 180.0
        calibration_summary.update(
            order=calibration.order,
            zero_rate_frequency_hz=c0,
            scale_factor_hz_per_deg_s=c1 * per_deg,
            curvature_hz_per_deg2_s2=c2 * per_deg**2,
        )
    return {
        "mode": calibration.side if calibration is not None else None,
        "mode_requested": settings.mode,
        "set_point": settings.set_point,
        "damping_ratio_model": settings.damping_ratio,
        "calibration": calibration_summary,
        "frequency_line": line,
        "locked_range_deg_s": [float(degrees.min()), float(degrees.max())] if locked else None,
        "rates": [_rate_summary(row) for row in rows],
        "shaker_level_v": values["shaker_level"],
    }


def _rate_summary(row: dict[str, Any]) -> dict[str, Any]:
    def number(value: float) -> float | None:
        return None if not math.isfinite(value) else float(value)

    return {
        "rate_deg_s": math.degrees(row["rate"]),
        "locked": row["locked"],
        "tracked_frequency_hz": number(row["tracked_frequency_hz"]),
        "tracked_frequency_spread_hz": number(row["tracked_frequency_spread_hz"]),
        "drive_frequency_hz": number(row["drive_frequency_hz"]),
        "amplitude": number(row["amplitude"]),
        "amplitude_relative_error": number(row["amplitude_relative_error"]),
        "phase_error_rms_rad": number(row["phase_error_rms_rad"]),
        "command_amplitude_vpp": number(row["command_amplitude_vpp"]),
        "rate_estimate_deg_s": number(math.degrees(row["rate_estimate"])),
        "rate_estimate_cross_validated_deg_s": number(math.degrees(row["rate_cross_validated"])),
        "lock_time_s": number(row["lock_time_s"]),
        "lock_losses": row["losses"],
        "updates": row["updates"],
    }


def _arrays(
    rows: list[dict],
    updates: list[dict[str, Any]],
    calibration: FmCalibration | None,
    unit: str,
) -> AnalysisResult:
    """The result's arrays; ``unit``: the anti-nodal probe's."""

    def column_of(key: str) -> np.ndarray:
        return np.array([row[key] for row in rows], dtype=float)

    arrays = {
        "rates_rad_s": ResultArray(column_of("rate"), "rad/s"),
        "locked": ResultArray(np.array([row["locked"] for row in rows]), ""),
        "tracked_frequency_hz": ResultArray(column_of("tracked_frequency_hz"), "Hz"),
        "amplitude_relative_error": ResultArray(column_of("amplitude_relative_error"), ""),
        "rate_estimate_rad_s": ResultArray(column_of("rate_estimate"), "rad/s"),
        "loop_time_s": ResultArray(np.array([u["t_s"] for u in updates], dtype=float), "s"),
        "loop_frequency_hz": ResultArray(np.array([u["frequency_hz"] for u in updates]), "Hz"),
        "loop_phase_error_rad": ResultArray(
            np.array([u["phase_error_rad"] for u in updates]), "rad"
        ),
        "loop_amplitude": ResultArray(np.array([u["amplitude"] for u in updates]), unit),
    }
    if calibration is not None:
        arrays["calibration_coefficients"] = ResultArray(
            np.array(calibration.coefficients), "Hz, Hz/(rad/s), Hz/(rad/s)^2"
        )
    return AnalysisResult(arrays=arrays, signal="tracked_frequency_hz", axes=("rates_rad_s",))


def _lines(rows: list[dict], summary: dict[str, Any], settings: LoopSettings) -> list[str]:
    lines = []
    for row in rows:
        degrees = math.degrees(row["rate"])
        if not row["locked"]:
            lines.append(f"{degrees:8.1f} deg/s: NOT LOCKED ({row['updates']} updates)")
            continue
        estimate = math.degrees(row["rate_estimate"])
        lines.append(
            f"{degrees:8.1f} deg/s: {row['tracked_frequency_hz']:.6f} Hz, amplitude "
            f"{100 * row['amplitude_relative_error']:+.2f} % of the set point, rate read "
            f"{estimate:.3f} deg/s, locked after {row['lock_time_s']:.0f} s"
        )
    calibration = summary["calibration"]
    lines.append(f"calibration: {calibration['source']}")
    if "scale_factor_hz_per_deg_s" in calibration:
        lines.append(
            f"scale factor {1e3 * calibration['scale_factor_hz_per_deg_s']:.4f} mHz per deg/s, "
            f"curvature {1e6 * calibration['curvature_hz_per_deg2_s2']:.4g} uHz per (deg/s)^2; "
            f"tracked the {summary['mode']} mode"
        )
        if summary["mode"] != settings.mode and settings.mode != "antinode":
            lines.append(
                f"asked for the {settings.mode} mode, tracked the {summary['mode']}: the nodal "
                "probe or the rate's sign is the other way round on this rig"
            )
    return lines
