"""resonance-tracking on the simulated rig, through the real drivers, against the world's truth.

The truth is the world's: ``labgyro sim info --rate R --json`` (the model's undamped
natural frequencies) for the runs made by ``labgyro run``, ``rig.world.truth`` for the
others; never a number copied from a run. The targets (issue 33): lock within 60 s of
rig time starting 0.1 Hz off; the tracked frequency within 5 mHz of one of the world's
natural frequencies at 0, 90, 180 and 360 deg/s; the anti-nodal amplitude within 2 % of
its set point; the rate read from the frequency within the larger of 2 deg/s and 1 % of
the rate from 90 deg/s up; all with the shaker's white noise at noise-sigma's level (1 V
RMS) on the simulated rig at zeta 0.005, and on the rig calibrated from the thesis's
data (``labgyro sim calibrate manuals/data/thesis-measured.toml``, zeta 0.080).
"""

import contextlib
import dataclasses
import io
import json
import math
import re
from pathlib import Path

import pytest

from drivers.interfaces import InterlockError
from labgyro import cli
from labgyro.errors import InputError
from labgyro.rig import build_rig
from labgyro.rig_config import load_rig_config
from labgyro.storage.reader import RunReader
from labgyro.storage.schema import RunStatus
from protocols.base import PlanError, dry_run, run_protocol
from protocols.noise_sigma import NoiseSigma
from protocols.registry import get_protocol
from protocols.segments import protocol_records
from protocols.session import RunControl

from .conftest import simulated_config
from .test_safety import assert_safe

PROTOCOL = get_protocol("resonance-tracking")
RATES_DEG_S = (0.0, 90.0, 180.0, 360.0)
THESIS = Path(__file__).resolve().parents[2] / "manuals" / "data" / "thesis-measured.toml"
#: noise-sigma's shaker level, V RMS (the thesis's Section 5.4 experiment).
NOISE_SIGMA_LEVEL = next(p.default for p in NoiseSigma.parameters if p.name == "shaker_level")
#: Updates held per rate here (the default 20 takes longer and measures the same).
HOLD = "10"


def labgyro(*arguments: str) -> tuple[int, str]:
    """``labgyro ARGUMENTS`` in process: exit status and stdout."""
    out = io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(io.StringIO()):
        status = cli.main(list(arguments))
    return status, out.getvalue()


def sim_info(rate_deg_s: float, *rig: str) -> list[float]:
    """The world's natural frequencies at a rate, Hz, from ``labgyro sim info --json``."""
    status, out = labgyro("sim", "info", "--rate", f"{rate_deg_s:g}deg/s", "--json", *rig)
    assert status == 0
    return json.loads(out)["natural_frequencies_hz"]


def rate_target(rate_deg_s: float) -> float:
    return max(2.0, 0.01 * abs(rate_deg_s))


@pytest.fixture(scope="module")
def noisy_run(tmp_path_factory):
    """``labgyro run resonance-tracking --param rates=0,90,180,360deg/s --json`` on the
    simulated rig, started 0.1 Hz above the world's stationary frequency, with the
    shaker's white noise at noise-sigma's level throughout."""
    folder = tmp_path_factory.mktemp("tracking")
    start = sim_info(0.0)[0] + 0.1
    status, out = labgyro(
        "run", "resonance-tracking", "--json", "--output", str(folder),
        "--param", "rates=0,90,180,360deg/s", "--param", f"drive_frequency={start!r}Hz",
        "--param", f"shaker_level={NOISE_SIGMA_LEVEL}V", "--param", f"hold_updates={HOLD}",
    )  # fmt: skip
    document = json.loads(out)
    assert status == 0, document["reason"]
    truth = {rate: sim_info(rate) for rate in RATES_DEG_S}
    return document, truth


def check_targets(results: dict, truth: dict[float, list[float]]) -> None:
    rows = {row["rate_deg_s"]: row for row in results["rates"]}
    assert sorted(rows) == sorted(truth)
    for rate, row in rows.items():
        assert row["locked"], rate
        assert row["lock_time_s"] <= 60.0, (rate, row["lock_time_s"])
        nearest = min(abs(row["tracked_frequency_hz"] - f) for f in truth[rate])
        assert nearest < 5e-3, (rate, row["tracked_frequency_hz"], truth[rate])
        assert abs(row["amplitude_relative_error"]) < 0.02, (rate, row)
        if rate >= 90.0:
            for read in (row["rate_estimate_deg_s"], row["rate_estimate_cross_validated_deg_s"]):
                assert abs(read - rate) <= rate_target(rate), (rate, read)
    assert results["mode"] == "lower"  # the frequency falls with rate
    lower = [truth[rate][0] for rate in sorted(truth)]
    tracked = [rows[rate]["tracked_frequency_hz"] for rate in sorted(truth)]
    assert all(abs(t - f) < 5e-3 for t, f in zip(tracked, lower, strict=True))


def test_the_loop_meets_the_targets_at_zeta_0_005_with_the_shakers_noise(noisy_run):
    document, truth = noisy_run
    assert document["status"] == "complete"
    check_targets(document["results"], truth)
    assert document["results"]["calibration"]["source"].startswith("run")
    assert document["results"]["shaker_level_v"] == NOISE_SIGMA_LEVEL
    with RunReader(Path(document["run_file"])) as reader:
        shaker = [e.command for e in reader.events() if e.instrument.startswith("KCF")]
    assert any("white_noise(1.0)" in command for command in shaker)  # the noise was on


def test_every_update_is_in_the_run_file_and_its_command_on_the_wire(noisy_run):
    document, _ = noisy_run
    with RunReader(Path(document["run_file"])) as reader:
        updates = [record["loop"] for record in protocol_records(reader, "loop")]
        wire = [e.command.strip() for e in reader.events() if e.instrument.startswith("SRS")]
    keys = {"t_s", "frequency_hz", "phase_error_rad", "amplitude", "command_frequency_hz",
            "command_amplitude_vpp", "state"}  # fmt: skip
    assert updates and all(keys <= set(update) for update in updates)
    assert sum(row["updates"] for row in document["results"]["rates"]) == len(updates)
    sent = [command for command in wire if command.startswith(("FREQ ", "AMPL "))]
    for update in updates:  # each update's command, in order, as the DS345 received it
        tune = f"FREQ {update['command_frequency_hz']:.6f}".rstrip("0").rstrip(".")
        level = f"AMPL {update['command_amplitude_vpp']:.6f}".rstrip("0").rstrip(".") + "VP"
        position = sent.index(tune)
        assert sent[position + 1] == level
        sent = sent[position + 2 :]
    times = [update["t_s"] for update in updates]
    assert times == sorted(times)


def test_the_lock_states_and_the_figures_are_recorded(noisy_run):
    document, _ = noisy_run
    with RunReader(Path(document["run_file"])) as reader:
        states = [record["loop"]["state"] for record in protocol_records(reader, "loop")]
        notes = [r["note"] for r in protocol_records(reader, "note")]
        stored = [r for r in reader.results().values() if r.analysis == "resonance-tracking"]
    assert states[0] == "acquiring" and "locked" in states
    assert sum("locked after" in note for note in notes) == len(RATES_DEG_S)
    assert len(stored) == 1 and "calibration_coefficients" in stored[0].result.arrays
    names = sorted(Path(path).stem.rsplit("-", 1)[1] for path in document["figures"])
    assert names == ["loop", "rates"]


@pytest.fixture(scope="module")
def thesis_rig(tmp_path_factory) -> Path:
    """The rig calibrated from the thesis's data: ``labgyro sim calibrate``'s rig file."""
    path = tmp_path_factory.mktemp("thesis") / "thesis-rig.toml"
    status, _ = labgyro("sim", "calibrate", str(THESIS), "--out", str(path))
    assert status == 0
    return path


def test_the_loop_meets_the_targets_on_the_rig_calibrated_from_the_thesis(thesis_rig, tmp_path):
    config = load_rig_config(thesis_rig)
    zeta = config.simulation.damping_ratio
    assert zeta > 0.05  # the calibrated ring is 16 times as damped as the default one
    with build_rig(config) as rig:
        world = rig.world
        given = {
            "drive_frequency": world.truth(0.0).natural_frequencies_hz[0] + 0.1,
            "damping_ratio": zeta,  # the loop's model of the ring: the ring's (ring-down)
            "hold_updates": HOLD,
        }
        outcome = run_protocol(PROTOCOL, rig, given, directory=tmp_path)
        truth = {r: list(world.truth(math.radians(r)).natural_frequencies_hz) for r in RATES_DEG_S}
        assert_safe(rig)
    assert outcome.status is RunStatus.COMPLETE, outcome.reason
    check_targets(outcome.result.summary, truth)


def test_a_rate_step_loses_the_lock_and_the_loop_recovers_it(tmp_path):
    """The table is jogged to 30 deg/s behind the loop's back once it holds at rest: the
    mode moves 66 mHz (1.3 half-bandwidths), the lock is lost, noted, and found again at
    the new rate's natural frequency. The loop's records reach RunControl.on_record."""
    seen = []
    with build_rig(simulated_config()) as rig:

        def step_the_rate(record):
            seen.append(record)
            locked = [r for r in seen if r.get("loop", {}).get("amplitude_settled")]
            if len(locked) == 3 and record.get("loop", {}).get("state") == "locked":
                rig.table.jog(math.radians(30.0))

        control = RunControl(on_record=step_the_rate)
        given = {"rates": "0", "hold_updates": "12", "lock_timeout": "40"}
        outcome = run_protocol(PROTOCOL, rig, given, directory=tmp_path, control=control)
        moved = rig.world.truth(math.radians(30.0)).natural_frequencies_hz
    assert outcome.status is RunStatus.COMPLETE, outcome.reason
    row = outcome.result.summary["rates"][0]
    assert row["locked"] and row["lock_losses"] == 1
    assert abs(row["tracked_frequency_hz"] - moved[0]) < 5e-3
    assert any("LOST LOCK" in record.get("note", "") for record in seen)
    assert sum("loop" in record for record in seen) == row["updates"]


def test_no_lock_fails_the_step_with_its_data_and_leaves_the_rig_safe(rig, tmp_path):
    """Bounds 10.5 to 10.9 Hz keep the loop off the 10.4 Hz mode: no lock in 8 s."""
    given = {"rates": "0", "drive_frequency": "10.7", "frequency_span": "0.2", "lock_timeout": "8"}
    outcome = run_protocol(PROTOCOL, rig, given, directory=tmp_path)
    assert outcome.status is RunStatus.FAILED
    assert "no lock within 8 s" in outcome.reason and "0 deg/s" in outcome.reason
    assert_safe(rig)
    with RunReader(outcome.run_file) as reader:
        updates = [record["loop"] for record in protocol_records(reader, "loop")]
        tracked = [record["tracked"] for record in protocol_records(reader, "tracked")]
    assert len(updates) >= 7 and updates[-1]["at_bound"]
    assert updates[-1]["command_frequency_hz"] == pytest.approx(10.5)
    assert tracked == [dict(tracked[0], locked=False)]


def test_without_require_lock_the_unlocked_rate_is_reported_and_the_run_goes_on(rig, tmp_path):
    given = {
        "rates": "0",
        "drive_frequency": "10.7",
        "frequency_span": "0.2",
        "lock_timeout": "5",
        "require_lock": "false",
    }
    outcome = run_protocol(PROTOCOL, rig, given, directory=tmp_path)
    assert outcome.status is RunStatus.COMPLETE, outcome.reason
    row = outcome.result.summary["rates"][0]
    assert row["locked"] is False and row["tracked_frequency_hz"] is None
    assert row["rate_estimate_deg_s"] is None
    assert any("NOT LOCKED" in line for line in outcome.result.lines)


def test_stop_refuses_a_retune_before_a_byte_is_sent(rig):
    rig.generator.sine(10.4, 0.2)
    rig.stop("test STOP")
    sent = len(rig.generator.transport.transcript)
    with pytest.raises(InterlockError, match="STOP is latched"):
        rig.generator.retune(10.41, 0.3)
    assert len(rig.generator.transport.transcript) == sent
    assert rig.world.generator.amplitude == rig.world.generator.limits.min_amplitude


def test_the_dry_run_lists_the_loops_bounds_and_checks_them_against_the_rig():
    config = simulated_config()
    plan = dry_run(PROTOCOL, config, {})
    loops = [step.description for step in plan.steps if step.description.startswith("loop")]
    assert len(loops) == len(RATES_DEG_S)
    assert all(
        "frequency within 8.9 to 11.9 Hz, amplitude within 0.01 to 5 Vpp" in d for d in loops
    )
    assert "phase loop gain margin 8.31, phase margin 57 deg" in loops[0]
    with pytest.raises(PlanError, match="excitation amplitude 8 Vpp exceeds the rig's limit 5 Vpp"):
        dry_run(PROTOCOL, config, {"amplitude_max": "8"})
    narrow = dataclasses.replace(
        config, limits=dataclasses.replace(config.limits, max_excitation_frequency=11.0)
    )
    with pytest.raises(PlanError, match=r"frequency 11\.9 Hz exceeds the rig's limit 11"):
        dry_run(PROTOCOL, narrow, {})
    with pytest.raises(PlanError, match="phase loop's gains are unstable"):
        dry_run(PROTOCOL, config, {"phase_kp": "4", "phase_ki": "4"})
    with pytest.raises(PlanError, match=r"12 cycles at the loop's lowest frequency 8\.9 Hz"):
        dry_run(PROTOCOL, config, {"window_cycles": "12"})


def test_a_stored_calibration_reads_rates_it_was_not_fitted_at(noisy_run, tmp_path):
    """The calibration of the noisy run (0, 90, 180, 360 deg/s) reads 270 deg/s."""
    document, _ = noisy_run
    start = sim_info(270.0)[0] + 0.05
    given = {
        "rates": "270",
        "drive_frequency": start,
        "calibration": document["run_file"],
        "hold_updates": "5",
    }
    with build_rig(simulated_config()) as rig:
        outcome = run_protocol(PROTOCOL, rig, given, directory=tmp_path)
    assert outcome.status is RunStatus.COMPLETE, outcome.reason
    summary = outcome.result.summary
    assert summary["calibration"]["source"] == f"stored: {document['run_file']}"
    assert abs(summary["rates"][0]["rate_estimate_deg_s"] - 270.0) <= rate_target(270.0)


def test_a_calibration_file_of_another_mode_or_no_run_is_refused(noisy_run, tmp_path):
    document, _ = noisy_run
    with pytest.raises(InputError, match="tracked the lower mode"):
        dry_run(
            PROTOCOL, simulated_config(), {"calibration": document["run_file"], "mode": "upper"}
        )
    missing = tmp_path / "missing.h5"
    with pytest.raises(InputError, match=f"calibration file {re.escape(str(missing))}"):
        dry_run(PROTOCOL, simulated_config(), {"calibration": str(missing)})


def test_a_set_point_beyond_the_amplitude_bound_fails_locked_but_unsettled(rig, tmp_path):
    """1 mm needs about 9 Vpp at rest; the loop may command 0.5 Vpp: the phase locks, the
    amplitude stays at its bound, about 54 um, and the step says which of the two failed."""
    given = {"rates": "0", "set_point": "1mm", "amplitude_max": "0.5", "lock_timeout": "20"}
    outcome = run_protocol(PROTOCOL, rig, given, directory=tmp_path)
    assert outcome.status is RunStatus.FAILED
    assert "locked, but the amplitude not within +-1 % of its set point" in outcome.reason
    with RunReader(outcome.run_file) as reader:
        last = protocol_records(reader, "loop")[-1]["loop"]
    assert last["state"] == "locked" and last["command_amplitude_vpp"] == 0.5
    assert last["amplitude"] == pytest.approx(54e-6, rel=0.1)
    assert_safe(rig)
