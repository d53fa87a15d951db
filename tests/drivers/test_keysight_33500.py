"""Keysight 33500 driver: the SCPI bytes of every command, SYST:ERR? after each, ranges, safety.

The expected bytes are the 33500 Series guide's command forms (``FREQ 10.4``,
``VOLT:OFFS 0.5``, ``OUTP:LOAD INF``), LF-terminated, and its error replies
(``+0,"No error"``, ``-222,"Data out of range"``).
"""

import math

import pytest

import drivers.transport
from drivers.interfaces import (
    CommandRejected,
    FunctionGenerator,
    InstrumentTimeout,
    LimitError,
    ProtocolError,
    SafeStateError,
)
from drivers.keysight_33500 import (
    Keysight33500,
    Keysight33500Settings,
    number,
    parse_error,
    parse_identity,
)
from drivers.transport import LineSettings

IDN = b"Keysight Technologies,33522B,MY52400012,4.03-1.19-2.00-52-00\n"
NO_ERROR = b'+0,"No error"\n'
OUT_OF_RANGE = b'-222,"Data out of range"\n'


#: What the safe state sends after the sweep: burst, AM, FM and PM off, each checked.
MODULATIONS_OFF = [
    pair
    for command in (b"BURS:STAT OFF", b"AM:STAT OFF", b"FM:STAT OFF", b"PM:STAT OFF")
    for pair in (
        (command + b"\n", b""),
        (b"SYST:ERR?\n", b'+0,"No error"\n'),
    )
]


def generator(port, **settings) -> Keysight33500:
    line = LineSettings(write_terminator=b"\n", read_terminators=(b"\n",), timeout=0.1)
    return Keysight33500(port, Keysight33500Settings(line=line, **settings))


def setting(command: bytes, error: bytes = NO_ERROR) -> list[tuple[bytes, bytes]]:
    """A setting written without reply, then the SYST:ERR? that checks it."""
    return [(command + b"\n", b""), (b"SYST:ERR?\n", error)]


def test_the_driver_is_a_function_generator(scripted):
    assert isinstance(generator(scripted([])), FunctionGenerator)


def test_default_settings_are_lf_both_ways_and_a_high_impedance_load():
    settings = Keysight33500Settings()
    assert (settings.line.write_terminator, settings.line.read_terminators) == (b"\n", (b"\n",))
    assert settings.load == "INF" and settings.expected_model == "335"
    assert settings.amplitude_range == (0.002, 20.0)  # 1 mVpp to 10 Vpp into 50 ohm, doubled
    assert Keysight33500Settings(load=50).amplitude_range == (0.001, 10.0)


def test_a_load_other_than_inf_or_50_is_refused():
    with pytest.raises(ValueError, match="'INF' or 50"):
        Keysight33500Settings(load=75)


def test_identify_returns_the_identification(scripted):
    assert generator(scripted([(b"*IDN?\n", IDN)])).identify() == IDN.decode().strip()


@pytest.mark.parametrize(
    "reply",
    [
        b"Keysight Technologies,34461A,MY1,A.02\n",
        b"StanfordResearchSystems,DS345,1,1\n",
        b"garbage\n",
        b"Keysight Technologies,33522B,MY1\n",
    ],
)
def test_identify_refuses_another_instrument(scripted, reply):
    with pytest.raises(ProtocolError, match="model with 335") as caught:
        generator(scripted([(b"*IDN?\n", reply)])).identify()
    assert caught.value.raw == reply.rstrip(b"\n")


def test_open_checks_the_identity_and_reads_out_stale_errors(scripted, monkeypatch):
    port = scripted([(b"*IDN?\n", IDN), (b"SYST:ERR?\n", OUT_OF_RANGE), (b"SYST:ERR?\n", NO_ERROR)])
    monkeypatch.setattr(drivers.transport, "open_port", lambda url, line: port)
    generator = Keysight33500.open("socket://192.0.2.7:5025")
    assert generator.transport.instrument == "Keysight 33500 (socket://192.0.2.7:5025)"
    assert generator.stale_errors == ((-222, "Data out of range"),)
    assert not port.closed


def test_open_refuses_another_instrument_and_closes_the_port(scripted, monkeypatch):
    port = scripted([(b"*IDN?\n", b"Keysight Technologies,34461A,MY1,A.02\n")])
    monkeypatch.setattr(drivers.transport, "open_port", lambda url, line: port)
    with pytest.raises(ProtocolError, match=r"\*IDN\?"):
        Keysight33500.open("socket://192.0.2.7:5025")
    assert port.closed


@pytest.mark.parametrize(
    ("call", "script"),
    [
        (lambda g: g.set_frequency(10.5), setting(b"FREQ 10.5")),
        (lambda g: g.set_frequency(1e-6), setting(b"FREQ 1e-06")),
        (lambda g: g.set_frequency(20e6), setting(b"FREQ 20000000")),
        (lambda g: g.set_amplitude(2.5), setting(b"VOLT 2.5")),
        (lambda g: g.set_offset(-0.25), setting(b"VOLT:OFFS -0.25")),
        (lambda g: g.set_offset(-0.0), setting(b"VOLT:OFFS 0")),
        (lambda g: g.output_on(), setting(b"OUTP ON")),
        (lambda g: g.output_off(), setting(b"OUTP OFF")),
        (lambda g: g.modulation_off(), setting(b"SWE:STAT OFF")),
        (lambda g: g.trigger(), setting(b"*TRG")),
    ],
    ids=lambda value: "" if callable(value) else value[0][0].decode().strip(),
)
def test_each_setting_is_followed_by_syst_err(scripted, call, script):
    call(generator(scripted(script)))


def test_sine_sets_sweep_off_function_load_unit_then_zeroes_the_offset_before_the_amplitude(
    scripted,
):
    script = [
        *setting(b"SWE:STAT OFF"),
        *setting(b"FUNC SIN"),
        *setting(b"OUTP:LOAD INF"),
        *setting(b"VOLT:UNIT VPP"),
        *setting(b"FREQ 10.4"),
        *setting(b"VOLT:OFFS 0"),
        *setting(b"VOLT 2"),
        *setting(b"VOLT:OFFS 0.5"),
        *setting(b"OUTP ON"),
    ]
    generator(scripted(script)).sine(10.4, 2.0, 0.5)


def test_sine_into_50_ohm_without_offset_sets_it_once(scripted):
    script = [
        *setting(b"SWE:STAT OFF"),
        *setting(b"FUNC SIN"),
        *setting(b"OUTP:LOAD 50"),
        *setting(b"VOLT:UNIT VPP"),
        *setting(b"FREQ 1"),
        *setting(b"VOLT:OFFS 0"),
        *setting(b"VOLT 0.1"),
        *setting(b"OUTP ON"),
    ]
    generator(scripted(script), load=50).sine(1.0, 0.1)


def test_linear_single_trigger_sweep_sends_the_sweep_time_and_waits_for_the_bus(scripted):
    script = [
        *setting(b"FUNC SIN"),
        *setting(b"FREQ:STAR 5"),
        *setting(b"FREQ:STOP 15"),
        *setting(b"SWE:SPAC LIN"),
        *setting(b"SWE:TIME 8"),
        *setting(b"TRIG:SOUR BUS"),
        *setting(b"SWE:STAT ON"),
        *setting(b"*TRG"),
    ]
    drive = generator(scripted(script))
    assert drive.linear_sweep(5.0, 15.0, 0.125) == 0.125
    drive.trigger()


def test_continuous_log_sweep_downwards_repeats_on_the_immediate_trigger(scripted):
    script = [
        *setting(b"FUNC SIN"),
        *setting(b"FREQ:STAR 20"),
        *setting(b"FREQ:STOP 1"),
        *setting(b"SWE:SPAC LOG"),
        *setting(b"SWE:TIME 0.3333333333"),
        *setting(b"TRIG:SOUR IMM"),
        *setting(b"SWE:STAT ON"),
    ]
    rate = generator(scripted(script)).log_sweep(20.0, 1.0, 3.0, continuous=True)
    assert rate == pytest.approx(3.0, rel=1e-9) and rate == 1.0 / 0.3333333333


def test_an_error_after_a_setting_is_command_rejected_naming_command_and_error(scripted):
    script = [*setting(b"FREQ 10", OUT_OF_RANGE), (b"SYST:ERR?\n", NO_ERROR)]
    with pytest.raises(CommandRejected, match='-222,"Data out of range"') as caught:
        generator(scripted(script)).set_frequency(10.0)
    assert caught.value.command == "FREQ 10" and caught.value.raw == OUT_OF_RANGE.rstrip()


def test_every_queued_error_is_read_out_and_reported(scripted):
    script = [
        *setting(b"VOLT 1", b'-221,"Settings conflict"\n'),
        (b"SYST:ERR?\n", b'-113,"Undefined header"\n'),
        (b"SYST:ERR?\n", NO_ERROR),
    ]
    with pytest.raises(CommandRejected, match='-221,"Settings conflict"; -113,"Undefined header"'):
        generator(scripted(script)).set_amplitude(1.0)


def test_a_failing_setting_inside_sine_stops_the_sequence(scripted):
    script = [
        *setting(b"SWE:STAT OFF"),
        *setting(b"FUNC SIN", b'-113,"Undefined header"\n'),
        (b"SYST:ERR?\n", NO_ERROR),
    ]
    with pytest.raises(CommandRejected):
        generator(scripted(script)).sine(10.0, 1.0)


@pytest.mark.parametrize("reply", [b"OK\n", b"0\n", b"+0,No error\n", b"\xff\n"])
def test_a_malformed_error_reply_is_a_protocol_error(scripted, reply):
    with pytest.raises(ProtocolError, match=r"SYST:ERR\?.*the reply is not"):
        generator(scripted(setting(b"SWE:STAT OFF", reply))).modulation_off()


def test_a_silent_error_query_is_a_timeout(scripted):
    with pytest.raises(InstrumentTimeout, match=r"SYST:ERR\?"):
        generator(scripted([(b"SWE:STAT OFF\n", b""), (b"SYST:ERR?\n", None)])).modulation_off()


@pytest.mark.parametrize(
    ("call", "match"),
    [
        (
            lambda g: g.set_frequency(20e6 + 1.0),
            r"frequency 20000001.0 Hz is not in \[1e-06, 2e\+07\]",
        ),
        (lambda g: g.set_frequency(0.0), "frequency 0.0 Hz"),
        (lambda g: g.set_frequency(math.nan), "frequency nan"),
        (lambda g: g.set_amplitude(20.5), r"amplitude 20.5 V pp is not in \[0.002, 20\]"),
        (lambda g: g.set_amplitude(0.001), "amplitude 0.001 V pp"),
        (lambda g: g.set_amplitude(math.nan), "amplitude nan"),
        (lambda g: g.set_offset(10.5), r"offset 10.5 V is not within \+-10 V"),
        (lambda g: g.sine(10.0, 8.0, 6.5), "peak output"),
        (lambda g: g.sine(50e6, 1.0), "frequency"),
        (lambda g: g.sine(10.0, 30.0), "amplitude"),
        (lambda g: g.sine(10.0, 1.0, -11.0), "offset"),
        (lambda g: g.retune(50e6, 1.0), "frequency 50000000.0 Hz"),
        (lambda g: g.retune(10.0, 20.5), "amplitude 20.5 V pp"),
        (lambda g: g.linear_sweep(5.0, 5.0, 1.0), "different from the start"),
        (lambda g: g.linear_sweep(5.0, 40e6, 1.0), "frequency 40000000.0"),
        (
            lambda g: g.log_sweep(1.0, 10.0, 2000.0),
            r"sweep rate 2000.0 Hz is not in \[4e-06, 1000\]",
        ),
        (lambda g: g.log_sweep(1.0, 10.0, 1e-6), "sweep rate 1e-06"),
        (lambda g: g.log_sweep(1.0, 10.0, 0.0), "sweep rate 0.0"),
    ],
)
def test_values_out_of_range_are_refused_with_nothing_on_the_wire(scripted, call, match):
    with pytest.raises(LimitError, match=match) as caught:
        call(generator(scripted([])))  # any write would fail the scripted port
    assert "refused before sending" in str(caught.value)


def test_retune_sends_the_frequency_and_the_amplitude_after_the_unit_once(scripted):
    script = [
        *setting(b"VOLT:UNIT VPP"),  # not yet set by this driver: first
        *setting(b"FREQ 10.4025"),
        *setting(b"VOLT 0.1875"),
        *setting(b"FREQ 10.403"),
        *setting(b"VOLT 0.19"),
    ]
    keysight = generator(scripted(script))
    keysight.retune(10.4025, 0.1875)
    keysight.retune(10.403, 0.19)


def test_retune_checks_the_peak_output_with_the_offset_last_set(scripted):
    keysight = generator(scripted(setting(b"VOLT:OFFS 4")))
    keysight.set_offset(4.0)
    with pytest.raises(LimitError, match=r"peak output \|4.0\| \+ 14.0/2 V"):
        keysight.retune(10.0, 14.0)  # 4 + 7 V exceeds the 10 V open-circuit output


def test_into_50_ohm_the_ranges_are_halved(scripted):
    with pytest.raises(LimitError, match=r"amplitude 10.5 V pp is not in \[0.001, 10\]"):
        generator(scripted([]), load=50).set_amplitude(10.5)
    generator(scripted(setting(b"VOLT 0.001")), load=50).set_amplitude(0.001)


def test_safe_state_is_minimum_amplitude_zero_offset_sweep_off_then_the_relay_open(scripted):
    script = [
        *setting(b"OUTP:LOAD INF"),
        *setting(b"VOLT 0.002"),
        *setting(b"VOLT:OFFS 0"),
        *setting(b"SWE:STAT OFF"),
        *MODULATIONS_OFF,
        *setting(b"OUTP OFF"),
    ]
    generator(scripted(script)).safe_state()


def test_a_failed_safe_state_is_reported_loudly_and_still_sends_the_rest(scripted):
    script = [
        *setting(b"OUTP:LOAD INF"),
        *setting(b"VOLT 0.002", OUT_OF_RANGE),
        (b"SYST:ERR?\n", NO_ERROR),
        *setting(b"VOLT:OFFS 0"),
        *setting(b"SWE:STAT OFF"),
        *MODULATIONS_OFF,
        (b"OUTP OFF\n", b""),
        (b"SYST:ERR?\n", None),
    ]
    with pytest.raises(SafeStateError, match="EXCITATION MAY STILL BE ON") as caught:
        generator(scripted(script)).safe_state()
    assert "OUTP OFF: no complete reply" in str(caught.value)
    assert '(VOLT 0.002: SYST:ERR? reports -222,"Data out of range"' in str(caught.value)


def test_close_and_with_block_reach_the_safe_state_and_close_the_port(scripted):
    script = [
        *setting(b"OUTP:LOAD 50"),
        *setting(b"VOLT 0.001"),
        *setting(b"VOLT:OFFS 0"),
        *setting(b"SWE:STAT OFF"),
        *MODULATIONS_OFF,
        *setting(b"OUTP OFF"),
    ]
    port = scripted(script)
    with generator(port, load=50):
        pass
    assert port.closed


def test_after_a_reconnect_the_output_goes_to_minimum_before_the_frequency_returns(scripted):
    script = [
        *setting(b"FREQ 10.4"),
        (b"*IDN?\n", IDN),
        (b"SYST:ERR?\n", NO_ERROR),
        *setting(b"OUTP:LOAD INF"),
        *setting(b"VOLT 0.002"),
        *setting(b"VOLT:OFFS 0"),
        *setting(b"SWE:STAT OFF"),
        *MODULATIONS_OFF,
        *setting(b"OUTP OFF"),
        *setting(b"FUNC SIN"),
        *setting(b"FREQ 10.4"),
    ]
    drive = generator(scripted(script))
    drive.set_frequency(10.4)
    drive.restore_after_reconnect()


@pytest.mark.parametrize(
    ("value", "text"),
    [(10.4, "10.4"), (2.0, "2"), (-0.0, "0"), (1e-6, "1e-06"), (30e6, "30000000")],
)
def test_numbers_are_plain_decimals(value, text):
    assert number(value) == text


def test_parse_error_reads_code_and_text():
    assert parse_error(b'-222,"Data out of range"', "gen") == (-222, "Data out of range")
    assert parse_error(b'+0,"No error"\r', "gen") == (0, "No error")


def test_parse_identity_takes_any_33500_model():
    raw = b"Agilent Technologies,33521A,MY1,1.0"
    assert parse_identity(raw, "gen", "335") == raw.decode()
