"""`labgyro rig check` on the simulated rig, as is and with one simulator quirk changed at a time.

The truth is the simulators' own settings (written from INSTRUMENTS.md, not from the
drivers): where one differs from the driver's guess, the check must name exactly that
rig-file key and a value that works; where none differs, it must confirm everything it
tests. The transcript shows that only queries went on the wire.
"""

import json

import pytest

from labgyro.bringup import check_rig
from labgyro.bringup.report import CONFIRMED, CONTRADICTED, NOT_TESTED
from labgyro.cli import main
from labgyro.storage.schema import Event
from tests.bringup.conftest import GENERATOR_QUERIES, QUIET_S, TABLE_QUERIES, simulated


def _mnemonic(event: Event) -> str:
    """The command of an exchange without terminator and argument (``MCO 0.1`` -> ``MCO``)."""
    text = event.command.strip("\r\n")
    return text if text.endswith("?") else text[:3]


def assert_only_queries(events: list[Event]) -> None:
    """Every exchange is a query of the check's lists: no motion, no output, no setting."""
    serial = [e for e in events if e.instrument.startswith(("Aerosmith", "SRS"))]
    assert serial, "the check sent nothing"
    for event in serial:
        allowed = TABLE_QUERIES if event.instrument.startswith("Aerosmith") else GENERATOR_QUERIES
        assert _mnemonic(event) in allowed, f"{event.command!r} to {event.instrument}"


def verdicts(report) -> dict[str, dict]:
    return {
        a["key"] or a["name"]: a
        for check in report.document()["instruments"]
        for a in check["assumptions"]
    }


def test_the_simulated_rig_confirms_every_tested_assumption_and_exits_0(tmp_path, capsys):
    transcript = tmp_path / "check.jsonl"
    code = main(["rig", "check", "--json", "--transcript", str(transcript)])
    document = json.loads(capsys.readouterr().out)
    assert code == 0 == document["exit_code"]
    statuses = {
        a["key"] or a["name"]: a["status"]
        for check in document["instruments"]
        for a in check["assumptions"]
    }
    assert set(statuses.values()) <= {CONFIRMED, NOT_TESTED}
    for key in (
        "table.terminator",
        "table.prompt",
        "table.error_markers",
        "table.argument_separator",
        "table.motion_complete_reply",
        "generator.terminator",
        "generator.reply_terminators",
        "generator.expected_model",
        "daq.channels[0].terminal",
        "shaker.output_channel",
    ):
        assert statuses[key] == CONFIRMED, key
    events = [Event.from_line(line) for line in transcript.read_bytes().splitlines(keepends=True)]
    assert_only_queries(events)
    pve = next(e for e in events if e.command == "PVE\r")
    assert pve.received == "0\r\n>"  # the simulated 1291BR's answer at rest, prompt included


def test_nothing_moves_or_is_energised_by_the_check():
    from labgyro.rig import build_rig

    config = simulated()
    events: list[Event] = []
    report = check_rig(config, on_event=events.append, quiet=QUIET_S)
    assert report.exit_code == 0
    assert_only_queries(events)
    with build_rig(config) as rig:  # a fresh world gives the state the check started from
        start = rig.world.generator.amplitude
    # The check's own world: its generator's amplitude and table never changed, by its
    # readings (the world's state is what the queries read back).
    table = next(c for c in report.instruments if c.role == "rate_table")
    generator = next(c for c in report.instruments if c.role == "generator")
    assert table.readings["rate_deg_s"] == 0.0
    assert table.readings["status_word"] == 0  # servo off, not moving
    assert generator.readings["amplitude"] == f"{start:g} VP"


MISMATCHES = [
    pytest.param({"table": {"terminator": b"\n"}}, {"table.terminator": "\r\n"}, id="table-LF"),
    pytest.param({"table": {"prompt": b"#"}}, {"table.prompt": "#"}, id="table-prompt"),
    pytest.param(
        {"table": {"error_reply": b"E01"}}, {"table.error_markers": ["E01"]}, id="table-error"
    ),
    pytest.param(
        {"table": {"argument_separator": "space"}},
        {"table.argument_separator": " "},
        id="table-separator",
    ),
    pytest.param(
        {"table": {"motion_complete_reply": 0}},
        {"table.motion_complete_reply": 0},
        id="table-mco",
    ),
    pytest.param(
        {"table": {"status_word": False}, "rig_table": {"query_status_word": True}},
        {"table.query_status_word": False},
        id="table-no-STA",
    ),
    pytest.param(
        {
            "table": {
                "fault_bits": ((5, "amplifier fault"),),
                "active_faults": ("amplifier fault",),
            },
            "rig_table": {"query_status_word": True},
        },
        {"table.fault_bits": [[5, "bit 5 of STA"]]},
        id="table-fault-bit",
    ),
    pytest.param(
        {"generator": {"terminators": (b"\r",)}}, {"generator.terminator": "\r\n"}, id="ds345-CR"
    ),
    pytest.param(
        {"generator": {"reply_terminator": b";"}},
        {"generator.reply_terminators": [";"]},
        id="ds345-reply-end",
    ),
    pytest.param(
        {"generator": {"identity": "StanfordResearchSystems,DS335,1234,1.0"}},
        {"generator.expected_model": "DS335"},
        id="ds345-model",
    ),
    pytest.param(
        {"daq": {"terminal_configurations": ("RSE",)}},
        {f"daq.channels[{k}].terminal": "RSE" for k in range(3)},
        id="daq-terminal",
    ),
]


@pytest.mark.parametrize(("quirks", "contradicted"), MISMATCHES)
def test_one_mismatched_simulator_knob_is_found_and_its_key_named(quirks, contradicted):
    events: list[Event] = []
    report = check_rig(simulated(**quirks), on_event=events.append, quiet=QUIET_S)
    found = {k: a for k, a in verdicts(report).items() if a["status"] == CONTRADICTED}
    assert set(found) == set(contradicted)
    for key, value in contradicted.items():
        assert found[key]["try"] == f"{key} = {json.dumps(value)}"
        assert found[key]["observed"]
    assert report.exit_code == 1
    assert_only_queries(events)


BENIGN = [
    pytest.param({"table": {"signed_arguments": True}}, "table.signed_arguments", id="signed"),
    pytest.param({"table": {"positive_direction": 0}}, "table.positive_direction", id="dir"),
    pytest.param({"generator": {"min_amplitude": 0.05}}, "generator.min_amplitude", id="floor"),
    pytest.param(
        {"generator": {"zero_amplitude_allowed": True}}, "generator.zero_output_allowed", id="zero"
    ),
    pytest.param({"generator": {"reply_terminator": b"\n"}}, None, id="ds345-LF-reply"),
    pytest.param({"generator": {"max_output": 2.0}}, "generator.max_output", id="ds345-output"),
    pytest.param(
        {"table": {"interlock_open": True, "interlock_reply": b"INTERLOCK"}},
        "table.interlock_markers",
        id="interlock",
    ),
    pytest.param(
        {"table": {"active_faults": ("amplifier fault",)}},
        "table.fault_bits",
        id="fault-unread",  # the driver does not read STA: the set bit is shown, not judged
    ),
]


@pytest.mark.parametrize(("quirks", "untested_key"), BENIGN)
def test_a_knob_no_query_can_show_is_reported_not_tested_and_the_rest_confirmed(
    quirks, untested_key
):
    report = check_rig(simulated(**quirks), quiet=QUIET_S)
    assert report.exit_code == 0
    table = verdicts(report)
    assert not [k for k, a in table.items() if a["status"] == CONTRADICTED]
    if untested_key is not None:
        assert table[untested_key]["status"] == NOT_TESTED
        assert table[untested_key]["observed"]


def test_a_present_fault_that_a_fault_bit_names_is_read_and_contradicts_nothing():
    fault = {"fault_bits": ((5, "amplifier fault"),), "active_faults": ("amplifier fault",)}
    driver = {"query_status_word": True, "fault_bits": ((5, "amplifier overheated"),)}
    report = check_rig(simulated(table=fault, rig_table=driver), quiet=QUIET_S)
    table = next(c for c in report.instruments if c.role == "rate_table")
    assert report.exit_code == 0
    assert table.readings["status_word"] == 1 << 5
    assert table.readings["faults"] == ["amplifier overheated"]  # the rig file's words


def test_an_instrument_that_does_not_answer_fails_the_check():
    config = simulated(table={"terminator": b"\x04"})  # a terminator no line end completes
    report = check_rig(config, quiet=QUIET_S)
    table = next(c for c in report.instruments if c.role == "rate_table")
    assert not table.answered
    assert "table.baudrate" in table.error
    assert report.exit_code == 1


def test_bad_input_exits_2(tmp_path, capsys):
    rig = tmp_path / "rig.toml"
    rig.write_text('[table]\nargument_separator = ","\n')
    assert main(["rig", "check", "--rig", str(rig)]) == 2
    assert "table.argument_separator ',' is not one of ''" in capsys.readouterr().err
