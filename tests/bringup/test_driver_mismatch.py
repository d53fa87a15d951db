"""The drivers against simulators that differ from their guesses: each failure names its key.

One simulator knob (or one rig-file key) is changed at a time; the driver's first
operation that depends on it must fail with an error whose text names the rig-file key
to change. Where the driver cannot see the difference by itself (the error reply, the
MCO meaning), `rig check` finds it: tests/bringup/test_rig_check.py.
"""

import math

import pytest

from drivers.interfaces import (
    CommandRejected,
    InstrumentError,
    InstrumentTimeout,
    InterlockError,
    ProtocolError,
    SafeStateError,
)
from labgyro.rig import build_rig
from labgyro.wrappers import unwrapped
from tests.bringup.conftest import simulated


def _table_rate(rig):
    return unwrapped(rig.table).rate()


def _table_max_rate(rig):
    unwrapped(rig.table).set_max_rate(math.radians(100.0))


def _table_jog_back(rig):
    table = unwrapped(rig.table)
    table.servo_on()
    table.jog(-math.radians(10.0))


def _table_servo_on(rig):
    unwrapped(rig.table).servo_on()


def _generator_full_output(rig):
    unwrapped(rig.generator).sine(10.0, 5.0)  # 2.5 V peak: within the driver's 5 V


def _generator_identity(rig):
    return unwrapped(rig.generator).identify()


def _generator_frequency(rig):
    return unwrapped(rig.generator).frequency()


def _generator_safe_state(rig):
    unwrapped(rig.generator).safe_state()


def _daq_start(rig):
    daq = unwrapped(rig.daq)
    daq.start()
    daq.stop()


CASES = [
    pytest.param(
        {"table": {"terminator": b"\n"}},
        _table_rate,
        InstrumentTimeout,
        "[table]",
        "terminator",
        id="table-terminator",
    ),
    pytest.param(
        {"table": {"prompt": b"#"}},
        _table_rate,
        InstrumentTimeout,
        "[table]",
        "prompt",
        id="table-prompt",
    ),
    pytest.param(
        {"table": {"argument_separator": "space"}},
        _table_max_rate,
        CommandRejected,
        "[table] argument_separator",
        "''",
        id="table-separator",
    ),
    pytest.param(
        {"rig_table": {"signed_arguments": True}},
        _table_jog_back,
        CommandRejected,
        "[table] signed_arguments",
        "True",
        id="table-signed",
    ),
    pytest.param(
        {"generator": {"terminators": (b"\r",)}},
        _generator_frequency,
        InstrumentTimeout,
        "[generator]",
        "terminator",
        id="ds345-terminator",
    ),
    pytest.param(
        {"generator": {"identity": "StanfordResearchSystems,DS335,1,1"}},
        _generator_identity,
        ProtocolError,
        "expected_model ([generator]",
        "DS345",
        id="ds345-model",
    ),
    pytest.param(
        {"generator": {"min_amplitude": 0.05}},
        _generator_safe_state,
        SafeStateError,
        "[generator] min_amplitude",
        "now 0.01 V",
        id="ds345-floor",
    ),
    pytest.param(
        {"rig_generator": {"zero_output_allowed": True}},
        _generator_safe_state,
        SafeStateError,
        "zero_output_allowed (now true)",
        "AMPL",
        id="ds345-zero",
    ),
    pytest.param(
        {"table": {"interlock_open": True, "interlock_reply": b"INTERLOCK"}},
        _table_servo_on,
        InstrumentError,
        "[table] interlock_markers",
        "INTERLOCK",
        id="table-interlock",
    ),
    pytest.param(
        {"generator": {"max_output": 2.0}},
        _generator_full_output,
        CommandRejected,
        "[generator] max_output",
        "execution error",
        id="ds345-max-output",
    ),
    pytest.param(
        {"daq": {"terminal_configurations": ("RSE",)}},
        _daq_start,
        InstrumentError,
        "daq.channels[0].terminal",
        "DIFF",
        id="daq-terminal",
    ),
]


@pytest.mark.parametrize(("quirks", "operation", "error", "key", "detail"), CASES)
def test_the_driver_fails_clearly_naming_the_key(quirks, operation, error, key, detail):
    rig = build_rig(simulated(**quirks))
    try:
        with pytest.raises(error) as raised:
            operation(rig)
    finally:
        rig.release()
    assert key in str(raised.value)
    assert detail in str(raised.value)


def test_a_reversed_dir_sense_fails_table_startups_move_check_naming_the_key(tmp_path):
    from labgyro.storage.schema import RunStatus
    from protocols.base import run_protocol
    from protocols.registry import get_protocol

    with build_rig(simulated(table={"positive_direction": 0})) as rig:
        outcome = run_protocol(get_protocol("table-startup"), rig, {}, directory=tmp_path)
        turned = math.degrees(rig.world.table.status().rate)
    assert outcome.status is RunStatus.FAILED
    assert isinstance(outcome.error, InterlockError)
    assert "changed by -10 deg after a relative move of 10 deg" in outcome.reason
    assert "turned the other way, set table.positive_direction" in outcome.reason
    assert turned == 0.0  # the failed check left the table stopped


def test_an_open_interlock_with_its_marker_configured_refuses_the_servo_and_nothing_moves():
    quirks = {"interlock_open": True, "interlock_reply": b"BRAKE ENGAGED"}
    with build_rig(simulated(table=quirks, rig_table={"interlock_markers": (b"BRAKE",)})) as rig:
        table = unwrapped(rig.table)
        with pytest.raises(InterlockError, match="interlock"):
            table.servo_on()
        assert not rig.world.table.servo
        link = rig.links["rate_table"]
        with link.lock:
            link.simulator.close_interlock()  # the knob released
        table.servo_on()
        table.jog(math.radians(10.0))
        with link.lock:
            rig.world.advance(1.0)
        assert rig.world.table.status().rate == pytest.approx(math.radians(10.0))
