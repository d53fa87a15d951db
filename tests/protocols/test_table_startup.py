"""table-startup and shutdown (Appendix C.1, C.1.1, C.2) on the simulated rig, real drivers.

The truth is the world's table (unwrapped positions, rad), read at the very moment the
protocol reads PPO or PVE through the driver; the event log is checked command by command.
"""

import json
import math
import re
import shutil

import numpy as np
import pytest

from drivers.interfaces import InterlockError
from labgyro.cli import main
from labgyro.errors import InputError
from labgyro.rig import build_rig
from labgyro.storage.reader import RunReader
from labgyro.storage.schema import RunStatus
from protocols.base import PlanError, dry_run, run_protocol
from protocols.registry import get_protocol
from protocols.segments import read_segments
from protocols.shutdown import shutdown_prompts
from protocols.table_startup import (
    CONTROLLER_ON,
    EMERGENCY_BRAKE,
    POWER_AND_GROUND,
    angle_change,
    hand_rotation_prompt,
    move_time,
    read_checks,
    startup_prompts,
)

from .conftest import simulated_config
from .test_safety import assert_safe

DEG = math.pi / 180.0
STARTUP = get_protocol("table-startup")
SHUTDOWN = get_protocol("shutdown")


class TruthTable:
    """The rig's table, recording the world's truth at every PPO and PVE it answers."""

    def __init__(self, table, world):
        self._table, self._world = table, world
        self.positions = []  # (read, world's unwrapped position), rad
        self.rates = []  # (read, world's rate), rad/s

    def __getattr__(self, name):
        return getattr(self._table, name)

    def position(self):
        read = self._table.position()
        self.positions.append((read, self._world.table.status().position))
        return read

    def rate(self):
        read = self._table.rate()
        self.rates.append((read, self._world.table.status().rate))
        return read


def watch(rig):
    """Put a TruthTable in place of the rig's table; return it."""
    rig.table = TruthTable(rig.table, rig.world)
    return rig.table


def table_commands(reader):
    return [e for e in reader.events() if e.instrument.startswith("Aerosmith 1291BR")]


def operator_events(reader):
    return [e for e in reader.events() if e.instrument == "operator"]


class Display:
    """An operator at the simulated rig: confirms (or declines ``decline``), may misturn."""

    def __init__(self, decline="", extra_turn=0.0):
        self.decline, self.extra_turn = decline, extra_turn
        self.world = None
        self.seen = []

    def ask(self, prompt):
        self.seen.append(prompt.title)
        if prompt.title == self.decline:
            return False
        if "rotate_by_hand" in prompt.action and self.extra_turn:
            self.world.table.displace(self.extra_turn)  # on top of the prompt's turn
        return True


def rig_with(display):
    rig = build_rig(simulated_config(), operator=display)
    display.world = rig.world
    return rig


@pytest.fixture
def started(rig, tmp_path):
    """One table-startup run with the defaults, its table's truth."""
    truth = watch(rig)
    outcome = run_protocol(STARTUP, rig, {}, directory=tmp_path)
    return rig, truth, outcome


# -- table-startup -------------------------------------------------------------------------


def test_startup_completes_and_reads_back_what_the_world_did(started):
    rig, truth, outcome = started
    assert outcome.status is RunStatus.COMPLETE, outcome.reason
    summary = outcome.result.summary
    assert summary["all_checks_passed"] is True
    assert summary["checks_passed"] == dict.fromkeys(
        ("hand_rotation", "relative_move", "jog_rate", "standstill"), True
    )
    # every PPO is the world's position modulo 360 deg, every PVE the world's rate
    for read, world in truth.positions:
        assert read == pytest.approx(world % (2 * math.pi), abs=1e-4 * DEG)
    for read, world in truth.rates:
        assert read == pytest.approx(world, abs=1e-4 * DEG)
    (_, w0), (_, w1) = truth.positions[:2]
    assert w1 - w0 == pytest.approx(180.0 * DEG, abs=1e-9)  # the world turned 180 deg
    assert summary["hand_rotation_deg"] == pytest.approx(180.0, abs=1e-3)
    assert summary["hand_rotation_deg"] == pytest.approx((w1 - w0) / DEG, abs=1e-3)
    w_end = truth.positions[-1][1]  # the last PPO is the move's end
    assert w_end - w1 == pytest.approx(10.0 * DEG, abs=1e-6)
    assert summary["relative_move_deg"] == pytest.approx((w_end - w1) / DEG, abs=1e-3)
    with RunReader(outcome.run_file) as reader:
        jog_end = len(read_checks(reader)["jog_rate"]["values"]) - 1  # PVE after the hold
    assert truth.rates[jog_end][1] == pytest.approx(360.0 * DEG, abs=1e-9)
    assert summary["jog_rate_deg_s"] == pytest.approx(truth.rates[jog_end][1] / DEG, abs=1e-3)
    # ACL50 makes the ramp to 360 deg/s take 7.2 s
    assert summary["jog_reached_s"] == pytest.approx(7.2, abs=0.15)
    assert summary["standstill_rate_deg_s"] == 0.0
    _, rate, _ = rig.world.table.motion(np.array(rig.world.time))
    assert float(rate) == 0.0
    assert rig.world.table.servo is True  # SRV1: left on for the experiment that follows
    assert_safe(rig)


def test_event_log_holds_the_c11_command_sequence_in_order(started):
    _, _, outcome = started
    with RunReader(outcome.run_file) as reader:
        events = table_commands(reader)
        everything = reader.events()
    sent = " ".join(e.command.strip() for e in events)
    # SRV1 MXV500 VEL50 ACL50 PPO PPO (DIR1) RMO10 PPO... (DIR1) JOG360 PVE... STO PVE... and
    # the run's closing safe state, STO
    pattern = (
        r"SRV1 MXV500 VEL50 ACL50 PPO PPO DIR1 RMO10 (PPO ){2,}DIR1 JOG360 (PVE ){2,}STO "
        r"(PVE ){2,}STO"
    )
    assert re.fullmatch(pattern, sent), sent
    assert all(e.error is None for e in events)
    # the turn by hand comes between the two PPO, every other prompt before SRV1
    order = [
        "hand" if e.instrument == "operator" and "by hand" in e.command else e.command.strip()
        for e in everything
        if e.instrument == "operator" or e.instrument.startswith("Aerosmith")
    ]
    first_ppo = order.index("PPO")
    assert order[first_ppo : first_ppo + 3] == ["PPO", "hand", "PPO"]
    srv1 = order.index("SRV1")
    assert order[:srv1] == [e for e in order[:srv1] if e != "PPO"]
    assert len(order[:srv1]) == len(startup_prompts(STARTUP.resolve({})))
    # PVE replies: the ramp to 360 deg/s, the check, then the stop
    pve = [float(e.reply) for e in events if e.command == "PVE\r"]
    assert max(pve) == 360.0 and pve[-1] == 0.0


def test_every_manual_step_is_an_operator_event_with_its_safety_note(started):
    _, _, outcome = started
    values = STARTUP.resolve({})
    expected = [*startup_prompts(values), hand_rotation_prompt(values["hand_rotation"])]
    with RunReader(outcome.run_file) as reader:
        logged = [json.loads(e.command) for e in operator_events(reader)]
        replies = [e.reply for e in operator_events(reader)]
    assert [item["title"] for item in logged] == [p.title for p in expected]
    assert [item["instruction"] for item in logged] == [p.instruction for p in expected]
    assert [item.get("safety", "") for item in logged] == [p.safety for p in expected]
    assert replies == ["confirmed"] * len(expected)
    by_title = {item["title"]: item.get("safety", "") for item in logged}
    assert by_title["BNC connections"] == POWER_AND_GROUND
    assert "POWER AND GROUND" in by_title["BNC connections"]
    assert by_title["Controller on"] == CONTROLLER_ON
    assert '"servo" switch is OFF' in CONTROLLER_ON and "brake" in CONTROLLER_ON
    assert "disengaged" in by_title["Emergency brake knob disengaged"]
    for title in ("Servo switch on", "Rate table initial startup", "Turn the table by hand"):
        assert EMERGENCY_BRAKE in by_title[title]
    assert "EMERGENCY BRAKE KNOB" in EMERGENCY_BRAKE and "UNATTENDED" in EMERGENCY_BRAKE


@pytest.mark.parametrize(
    ("sensors", "supply", "driver"),
    [("single", "Phoenix Contact 2938756", "ECL100"), ("dual", "TPSPU45E-210", "ECL134")],
)
@pytest.mark.parametrize("shaker_used", [True, False])
def test_the_prompts_name_the_hardware_chosen(sensors, supply, driver, shaker_used):
    prompts = startup_prompts(STARTUP.resolve({"sensors": sensors, "shaker_used": shaker_used}))
    text = " ".join(p.instruction for p in prompts)
    assert supply in text and driver in text
    other = {"ECL100": "ECL134", "ECL134": "ECL100"}[driver]
    assert other not in text
    shaker = next(p for p in prompts if p.title.startswith("Shaker"))
    assert ("turn the KCF PA5100 signal generator on" in shaker.instruction) is shaker_used
    assert ("keep the KCF PA5100 signal generator off" in shaker.instruction) is not shaker_used
    if shaker_used:
        assert "designated KCF PA5100" in shaker.safety


def test_results_are_stored_and_the_analysis_runs_again_from_the_file_alone(
    started, tmp_path, capsys
):
    _, _, outcome = started
    with RunReader(outcome.run_file) as reader:
        stored = reader.results()["table-startup-001"].result.arrays
        assert float(stored["hand_rotation_rad"].values) == pytest.approx(math.pi, abs=1e-5)
        assert stored["hand_rotation_rad"].unit == "rad"
        assert stored["jog_rate_rad_s"].unit == "rad/s"
        assert stored["checks_passed"].values.tolist() == [1, 1, 1, 1]
        segments = {s.label: s for s in read_segments(reader)}
        assert segments["jog"].tags["rate"] == pytest.approx(360.0 * DEG)
        assert segments["relative_move"].tags["angle"] == pytest.approx(10.0 * DEG)
        commanded = stored["rate_commanded_rad_s"].values
        assert commanded.shape == stored["rate_read_rad_s"].values.shape
    copy = tmp_path / "elsewhere" / outcome.run_file.name
    copy.parent.mkdir()
    shutil.copy(outcome.run_file, copy)
    assert main(["analyze", str(copy), "--json"]) == 0
    document = json.loads(capsys.readouterr().out)
    assert document["analysis"] == "table-startup"
    scalars = document["scalars"]
    assert scalars["hand_rotation_rad"]["value"] == pytest.approx(math.pi, abs=1e-5)
    assert scalars["relative_move_rad"]["value"] == pytest.approx(10.0 * DEG, abs=1e-5)
    assert scalars["jog_rate_rad_s"]["value"] == pytest.approx(2.0 * math.pi, abs=1e-5)
    with RunReader(copy) as reader:
        again = STARTUP.analyze(reader, STARTUP.resolve(reader.metadata.protocol_parameters))
    assert again.summary == outcome.result.summary
    assert len(again.figures["startup"]) == 2


@pytest.mark.parametrize("extra_deg", [-9.8, 12.5])
def test_a_wrong_hand_rotation_fails_naming_measured_and_expected(tmp_path, extra_deg):
    display = Display(extra_turn=extra_deg * DEG)
    with rig_with(display) as rig:
        outcome = run_protocol(STARTUP, rig, {}, directory=tmp_path)
        assert outcome.status is RunStatus.FAILED
        assert isinstance(outcome.error, InterlockError)
        measured = f"{180.0 + extra_deg:g}"
        assert (
            f"the position changed by {measured} deg when the table was turned 180 deg by hand"
            in outcome.reason
        )
        assert "check the encoder" in outcome.reason
        assert_safe(rig)
        with RunReader(outcome.run_file) as reader:
            assert reader.status is RunStatus.FAILED
            sent = [e.command.strip() for e in table_commands(reader)]
            record = read_checks(reader)["hand_rotation"]
        # nothing moved under the servo: no RMO, no JOG; the safe state's STO came last
        assert sent == ["SRV1", "MXV500", "VEL50", "ACL50", "PPO", "PPO", "STO"]
        assert record["passed"] is False
        assert record["measured"] == pytest.approx((180.0 + extra_deg) * DEG, abs=1e-5)


def test_a_counterclockwise_turn_and_move_across_the_wrap(rig, tmp_path):
    truth = watch(rig)
    given = {"hand_rotation": "-90", "relative_move": "-20", "jog_rate": "-90", "jog_hold": "0.5"}
    outcome = run_protocol(STARTUP, rig, given, directory=tmp_path)
    assert outcome.status is RunStatus.COMPLETE, outcome.reason
    summary = outcome.result.summary
    (p0, _), (p1, _) = truth.positions[:2]
    assert (p0 / DEG, p1 / DEG) == pytest.approx((0.0, 270.0), abs=1e-3)  # PPO wrapped
    assert summary["hand_rotation_deg"] == pytest.approx(-90.0, abs=1e-3)
    assert summary["relative_move_deg"] == pytest.approx(-20.0, abs=1e-3)
    assert summary["jog_rate_deg_s"] == pytest.approx(-90.0, abs=1e-3)
    with RunReader(outcome.run_file) as reader:
        sent = [e.command.strip() for e in table_commands(reader)]
    assert sent[sent.index("RMO20") - 1] == "DIR0"
    assert sent[sent.index("JOG90") - 1] == "DIR0"


def test_angle_change_and_move_time():
    assert angle_change(350 * DEG, 10 * DEG, 20 * DEG) == pytest.approx(20 * DEG)
    assert angle_change(10 * DEG, 350 * DEG, -20 * DEG) == pytest.approx(-20 * DEG)
    assert angle_change(0.0, 170.2 * DEG, 180 * DEG) == pytest.approx(170.2 * DEG)
    assert angle_change(0.0, 190 * DEG, 180 * DEG) == pytest.approx(190 * DEG)
    # triangular: 10 deg at 50 deg/s^2 never reaches 50 deg/s; trapezoidal: 100 deg
    assert move_time(10 * DEG, 50 * DEG, 50 * DEG) == pytest.approx(2 * math.sqrt(0.2))
    assert move_time(-100 * DEG, 50 * DEG, 50 * DEG) == pytest.approx(3.0)


def test_a_declining_operator_stops_the_startup_before_the_table_moves(tmp_path):
    display = Display(decline="Controller on")
    with rig_with(display) as rig:
        outcome = run_protocol(STARTUP, rig, {}, directory=tmp_path)
        assert outcome.status is RunStatus.FAILED
        assert "declined by the operator" in outcome.reason
        assert "Controller on" in outcome.reason
        assert display.seen[-1] == "Controller on"
        assert_safe(rig)
        assert rig.world.table.servo is False
        with RunReader(outcome.run_file) as reader:
            # the controller was never switched on: nothing is sent to it, not even STO
            assert [e.command.strip() for e in table_commands(reader)] == []
            assert operator_events(reader)[-1].reply == "declined"


@pytest.mark.parametrize(
    ("given", "expected"),
    [
        ({"jog_rate": "600"}, "jog rate 600 deg/s exceeds the rig's limit 500 deg/s"),
        (
            {"max_rate": "200", "jog_rate": "360"},
            "jog rate 360 deg/s exceeds the maximum rate (MXV) 200 deg/s",
        ),
        ({"max_rate": "600"}, "maximum rate (MXV) 600 deg/s exceeds the rig's limit 500 deg/s"),
        (
            {"profile_velocity": "300", "max_rate": "200", "jog_rate": "100"},
            "profile velocity (VEL) 300 deg/s exceeds the maximum rate (MXV) 200 deg/s",
        ),
        ({"acceleration": "400"}, "acceleration (ACL) 400 deg/s^2 exceeds the rig's limit 360"),
        ({"hand_rotation": "0.5"}, "could not tell it from no turn"),
        ({"relative_move": "-0.5"}, "could not tell it from no move"),
        ({"jog_rate": "0.5"}, "could not tell it from rest"),
        ({"relative_move": "400"}, "parameter relative_move: 400deg is above the maximum 350deg"),
        ({"sensors": "triple"}, "'triple' is not one of single, dual"),
        ({"shaker_used": "maybe"}, "'maybe' is not true or false"),
        ({"position_tolerance": "1 furlong"}, "unknown unit 'furlong'"),
        ({"speed": "3"}, "has no parameter 'speed'"),
    ],
)
def test_invalid_parameters_are_refused_before_anything_moves(rig, tmp_path, given, expected):
    with pytest.raises(InputError, match=re.escape(expected)):
        dry_run(STARTUP, rig.config, given)
    with pytest.raises(InputError, match=re.escape(expected)):
        run_protocol(STARTUP, rig, given, directory=tmp_path)
    assert list(tmp_path.iterdir()) == []
    assert len(rig.table.transport.transcript) == 0


def test_the_dry_run_lists_every_step_and_its_duration():
    plan = dry_run(STARTUP, simulated_config(), {}, rehearse=False)
    descriptions = [step.description for step in plan.steps]
    assert descriptions[-5].startswith("table: SRV1 (servo on), MXV 500 deg/s, VEL 50 deg/s")
    assert sum(d.startswith("operator: ") for d in descriptions) == 12
    # move 2*sqrt(0.2) s, ramp up 7.2 s, hold 2 s, ramp down 7.2 s
    assert plan.duration_s == pytest.approx(2 * math.sqrt(0.2) + 7.2 + 2.0 + 7.2)


# -- shutdown --------------------------------------------------------------------------------


def spin(rig, rate):
    """Leave the simulated table jogging at ``rate`` rad/s (world time advanced by the DAQ)."""
    rig.table.servo_on()
    rig.table.jog(rate)
    rig.daq.start()
    while rig.world.table.status().rate < rate:
        rig.daq.read_block(timeout=1.0)
    rig.daq.stop()


def test_shutdown_stops_switches_the_servo_off_and_prompts_in_order(rig, tmp_path):
    spin(rig, 90.0 * DEG)
    assert rig.world.table.status().rate == pytest.approx(90.0 * DEG)
    outcome = run_protocol(SHUTDOWN, rig, {}, directory=tmp_path)
    assert outcome.status is RunStatus.COMPLETE, outcome.reason
    assert rig.world.table.servo is False
    _, rate, acceleration = rig.world.table.motion(np.array(rig.world.time))
    assert float(rate) == 0.0 and float(acceleration) == 0.0
    assert_safe(rig)
    summary = outcome.result.summary
    assert summary["servo_off"] is True
    assert summary["standstill_rate_deg_s"] == 0.0
    # 90 deg/s at the rig's 360 deg/s^2 (the ACL the simulated table starts with) takes 0.25 s
    assert summary["standstill_after_s"] == pytest.approx(0.25, abs=0.11)
    assert summary["prompts_confirmed"] == summary["prompts"] == 7
    with RunReader(outcome.run_file) as reader:
        events = reader.events()
        sent = " ".join(e.command.strip() for e in table_commands(reader))
        titles = [json.loads(e.command)["title"] for e in operator_events(reader)]
    # STO, PVE until standstill, SRV0 (the driver's servo_off sends STO first); the
    # controller is then switched off by hand, so the closing safe state leaves it alone
    assert re.fullmatch(r"STO (PVE ){2,}STO SRV0", sent), sent
    assert titles == [p.title for p in shutdown_prompts()]
    assert titles == [
        "Servo switch off",
        "Controller off",
        "Engage the physical brake",
        "Driver power supply off",
        "Signal generators and amplifier off",
        "Unplug the devices",
        "Disconnect the BNC connections",
    ]
    # the generator and the shaker went to their safe state after SRV0, before the prompts
    kinds = [
        "operator"
        if e.instrument == "operator"
        else "SRV0"
        if e.command.startswith("SRV0")
        else "generator"
        if e.instrument.startswith("SRS DS345")
        else "shaker off"
        if e.command == "off()"
        else None
        for e in events
    ]
    kinds = [k for k in kinds if k is not None]
    first_prompt = kinds.index("operator")
    assert kinds.index("SRV0") < kinds.index("generator") < first_prompt
    assert "shaker off" in kinds[kinds.index("SRV0") : first_prompt]


def test_shutdown_after_startup_on_one_rig(started, tmp_path):
    rig, _, startup = started
    assert startup.status is RunStatus.COMPLETE
    assert rig.world.table.servo is True
    outcome = run_protocol(SHUTDOWN, rig, {}, directory=tmp_path)
    assert outcome.status is RunStatus.COMPLETE, outcome.reason
    assert rig.world.table.servo is False


def test_a_declining_operator_stops_the_shutdown_with_the_rig_safe(tmp_path):
    display = Display(decline="Engage the physical brake")
    with rig_with(display) as rig:
        outcome = run_protocol(SHUTDOWN, rig, {}, directory=tmp_path)
        assert outcome.status is RunStatus.FAILED
        assert "Engage the physical brake" in outcome.reason
        assert "declined by the operator" in outcome.reason
        assert rig.world.table.servo is False
        assert_safe(rig)
        assert display.seen == ["Servo switch off", "Controller off", "Engage the physical brake"]


@pytest.mark.parametrize(
    ("given", "expected"),
    [
        ({"stop_timeout": "0.5"}, "parameter stop_timeout: 0.5s is below the minimum 1s"),
        ({"stop_timeout": "2 furlong"}, "unknown unit 'furlong'"),
        ({"jog_rate": "10"}, "has no parameter 'jog_rate'"),
    ],
)
def test_invalid_shutdown_parameters_are_refused(rig, tmp_path, given, expected):
    with pytest.raises(InputError, match=re.escape(expected)):
        run_protocol(SHUTDOWN, rig, given, directory=tmp_path)
    assert list(tmp_path.iterdir()) == []
    assert len(rig.table.transport.transcript) == 0


def test_plan_errors_are_plan_errors():
    with pytest.raises(PlanError):
        dry_run(STARTUP, simulated_config(), {"jog_rate": "600"})
