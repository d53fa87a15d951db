"""SRS DS345 driver: exact bytes of every command, *ESR? after each setting, ranges, safe state."""

import math

import pytest
from hypothesis import given
from hypothesis import strategies as st

from drivers.interfaces import (
    CommandRejected,
    FunctionGenerator,
    InstrumentTimeout,
    LimitError,
    ProtocolError,
    SafeStateError,
)
from drivers.srs_ds345 import (
    DS345,
    AmplitudeUnit,
    DS345Settings,
    Waveform,
    parse_amplitude,
    parse_esr,
    parse_identity,
    vpp_of,
)
from drivers.transport import LineSettings

IDN = b"StanfordResearchSystems,DS345,12345,1.04\r"


def generator(port, **settings) -> DS345:
    line = LineSettings(
        stopbits=2, write_terminator=b"\n", read_terminators=(b"\r", b"\n"), timeout=0.1
    )
    return DS345(port, DS345Settings(line=line, **settings))


def setting(command: bytes, esr: bytes = b"0\r\n") -> list[tuple[bytes, bytes]]:
    """A setting written without reply, then the *ESR? that checks it."""
    return [(command + b"\n", b""), (b"*ESR?\n", esr)]


def test_the_driver_is_a_function_generator(scripted):
    assert isinstance(generator(scripted([])), FunctionGenerator)


def test_default_settings_are_9600_8n2_lf_and_cr_or_lf():
    line = DS345Settings().line
    assert (line.baudrate, line.bytesize, line.parity, line.stopbits) == (9600, 8, "N", 2)
    assert (line.write_terminator, line.read_terminators) == (b"\n", (b"\r", b"\n"))


def test_identify_returns_the_identification(scripted):
    assert generator(scripted([(b"*IDN?\n", IDN)])).identify() == IDN.decode().strip()


@pytest.mark.parametrize(
    "reply", [b"StanfordResearchSystems,DS335,1,1\r", b"garbage\r", b"a,DS345,b\r"]
)
def test_identify_refuses_another_instrument(scripted, reply):
    with pytest.raises(ProtocolError, match="not 'maker,DS345,serial,version'") as caught:
        generator(scripted([(b"*IDN?\n", reply)])).identify()
    assert caught.value.raw == reply.rstrip(b"\r")


@pytest.mark.parametrize(
    ("call", "script"),
    [
        (lambda g: g.reset(), setting(b"*RST")),
        (lambda g: g.clear_status(), setting(b"*CLS")),
        (lambda g: g.set_function(Waveform.TRIANGLE), setting(b"FUNC 2")),
        (lambda g: g.set_frequency(10.5), setting(b"FREQ 10.5")),
        (lambda g: g.set_frequency(1.000001), setting(b"FREQ 1.000001")),
        (lambda g: g.set_frequency(30.2e6), setting(b"FREQ 30200000")),
        (lambda g: g.set_amplitude(2.5), setting(b"AMPL 2.5VP")),
        (lambda g: g.set_amplitude_in(0.5, AmplitudeUnit.VRMS), setting(b"AMPL 0.5VR")),
        (lambda g: g.set_amplitude_in(-10.0, AmplitudeUnit.DBM), setting(b"AMPL -10DB")),
        (lambda g: g.set_offset(-0.25), setting(b"OFFS -0.25")),
        (lambda g: g.set_phase(math.pi / 2), setting(b"PHSE 90")),
        (lambda g: g.set_phase(-math.pi / 2), setting(b"PHSE 270")),
        (lambda g: g.modulation_off(), setting(b"MENA 0")),
        (lambda g: g.trigger(), setting(b"*TRG")),
    ],
    ids=lambda value: "" if callable(value) else value[0][0].decode().strip(),
)
def test_each_setting_is_followed_by_esr(scripted, call, script):
    call(generator(scripted(script)))


def test_sine_turns_modulation_off_and_zeroes_the_offset_before_the_amplitude(scripted):
    script = [
        *setting(b"MENA 0"),
        *setting(b"FUNC 0"),
        *setting(b"FREQ 10.4"),
        *setting(b"OFFS 0"),
        *setting(b"AMPL 2VP"),
        *setting(b"OFFS 0.5"),
    ]
    generator(scripted(script)).sine(10.4, 2.0, 0.5)


def test_retune_sends_the_frequency_and_the_amplitude_only(scripted):
    script = [*setting(b"FREQ 10.4025"), *setting(b"AMPL 0.1875VP")]
    generator(scripted(script)).retune(10.4025, 0.1875)


def test_retune_checks_the_peak_output_with_the_offset_last_set(scripted):
    ds345 = generator(scripted(setting(b"OFFS 2")))
    ds345.set_offset(2.0)
    with pytest.raises(LimitError, match=r"peak output \|2.0\| \+ 7.0/2 V"):
        ds345.retune(10.0, 7.0)  # 2 + 3.5 V exceeds the 5 V output; nothing more is sent


def test_sine_without_offset_sets_it_once(scripted):
    script = [
        *setting(b"MENA 0"),
        *setting(b"FUNC 0"),
        *setting(b"FREQ 1"),
        *setting(b"OFFS 0"),
        *setting(b"AMPL 0.1VP"),
    ]
    generator(scripted(script)).sine(1.0, 0.1)


def test_linear_single_trigger_sweep_sends_every_setting_and_rounds_the_rate(scripted):
    script = [
        *setting(b"FUNC 0"),
        *setting(b"TSRC 0"),
        *setting(b"STFR 5"),
        *setting(b"SPFR 15"),
        *setting(b"RATE 0.12"),
        *setting(b"MTYP 0"),
        *setting(b"MDWF 0"),
        *setting(b"MENA 1"),
        *setting(b"*TRG"),
    ]
    drive = generator(scripted(script))
    assert drive.linear_sweep(5.0, 15.0, 0.1234) == 0.12
    drive.trigger()


def test_continuous_log_sweep_downwards_is_a_repeating_ramp(scripted):
    script = [
        *setting(b"FUNC 0"),
        *setting(b"TSRC 1"),
        *setting(b"STFR 20"),
        *setting(b"SPFR 1"),
        *setting(b"RATE 1500"),
        *setting(b"MTYP 1"),
        *setting(b"MDWF 1"),
        *setting(b"MENA 1"),
    ]
    assert generator(scripted(script)).log_sweep(20.0, 1.0, 1490.0, continuous=True) == 1500.0


def test_queries_read_frequency_amplitude_and_offset(scripted):
    script = [(b"FREQ?\n", b"10.4\r"), (b"AMPL?\n", b"1.234VP\r"), (b"OFFS?\n", b"-0.5\r\n")]
    drive = generator(scripted(script))
    assert drive.frequency() == 10.4
    assert drive.amplitude() == (1.234, AmplitudeUnit.VPP)
    assert drive.offset() == -0.5


def test_event_status_reads_the_register(scripted):
    assert generator(scripted([(b"*ESR?\n", b"48\r")])).event_status() == 48


@pytest.mark.parametrize(
    ("esr", "words"),
    [
        (b"16\r", "an execution error"),
        (b"32\r", "a command error"),
        (b"4\r", "a query error"),
        (b"48\r", "an execution error and a command error"),
    ],
)
def test_an_error_bit_after_a_setting_is_command_rejected(scripted, esr, words):
    with pytest.raises(CommandRejected, match=words) as caught:
        generator(scripted(setting(b"FREQ 10", esr))).set_frequency(10.0)
    assert caught.value.command == "FREQ 10" and caught.value.raw == esr.rstrip(b"\r")


def test_bits_outside_the_error_mask_pass(scripted):
    generator(scripted(setting(b"FREQ 10", b"129\r"))).set_frequency(10.0)  # bits 0 and 7


def test_a_failing_setting_inside_sine_stops_the_sequence(scripted):
    script = [*setting(b"MENA 0"), *setting(b"FUNC 0"), *setting(b"FREQ 10", b"16\r")]
    with pytest.raises(CommandRejected):
        generator(scripted(script)).sine(10.0, 1.0)


def test_a_malformed_esr_is_a_protocol_error(scripted):
    with pytest.raises(ProtocolError, match="event status byte"):
        generator(scripted(setting(b"MENA 0", b"OK\r"))).modulation_off()


def test_a_silent_esr_is_a_timeout(scripted):
    with pytest.raises(InstrumentTimeout, match=r"\*ESR\?"):
        generator(scripted([(b"MENA 0\n", b""), (b"*ESR?\n", None)])).modulation_off()


@pytest.mark.parametrize(
    ("call", "match"),
    [
        (lambda g: g.set_frequency(30.2e6 + 1.0), "frequency 30200001.0 Hz"),
        (lambda g: g.set_frequency(0.0), "frequency 0.0 Hz"),
        (lambda g: g.set_frequency(math.nan), "frequency nan"),
        (lambda g: g.set_amplitude(10.5), "amplitude 10.5 V pp"),
        (lambda g: g.set_amplitude(0.001), "amplitude 0.001 V pp"),
        (lambda g: g.set_amplitude(math.nan), "amplitude nan"),
        (lambda g: g.set_amplitude_in(30.0, AmplitudeUnit.DBM), "amplitude 20.0"),
        (lambda g: g.set_amplitude_in(4.0, AmplitudeUnit.VRMS), "amplitude 11.3"),
        (lambda g: g.set_offset(5.5), "offset 5.5 V"),
        (lambda g: g.set_phase(math.inf), "phase inf"),
        (lambda g: g.sine(10.0, 4.0, 3.5), "peak output"),
        (lambda g: g.sine(50e6, 1.0), "frequency"),
        (lambda g: g.sine(10.0, 20.0), "amplitude"),
        (lambda g: g.sine(10.0, 1.0, -6.0), "offset"),
        (lambda g: g.retune(50e6, 1.0), "frequency 50000000.0 Hz"),
        (lambda g: g.retune(10.0, 10.5), "amplitude 10.5 V pp"),
        (lambda g: g.retune(10.0, math.nan), "amplitude nan"),
        (lambda g: g.linear_sweep(5.0, 5.0, 1.0), "different from the start"),
        (lambda g: g.linear_sweep(5.0, 40e6, 1.0), "frequency 40000000.0"),
        (lambda g: g.log_sweep(1.0, 10.0, 20e3), "sweep rate 20000.0"),
        (lambda g: g.log_sweep(1.0, 10.0, 0.0001), "sweep rate 0.0001"),
    ],
)
def test_values_out_of_range_are_refused_unsent(scripted, call, match):
    with pytest.raises(LimitError, match=match) as caught:
        call(generator(scripted([])))
    assert "refused before sending" in str(caught.value)


def test_ranges_are_settings(scripted):
    generator(scripted(setting(b"AMPL 20VP")), max_amplitude_vpp=20.0).set_amplitude(20.0)


def test_safe_state_is_modulation_off_zero_offset_minimum_amplitude(scripted):
    script = [*setting(b"MENA 0"), *setting(b"OFFS 0"), *setting(b"AMPL 0.01VP")]
    generator(scripted(script)).safe_state()


def test_a_failed_safe_state_is_reported_loudly(scripted):
    script = [*setting(b"OFFS 0"), *setting(b"AMPL 0.01VP")]  # still sent after the failure
    with pytest.raises(SafeStateError, match="EXCITATION MAY STILL BE ON") as caught:
        generator(scripted([(b"MENA 0\n", b""), (b"*ESR?\n", None), *script])).safe_state()
    assert isinstance(caught.value.__cause__, InstrumentTimeout)
    assert "(MENA 0: no complete reply" in str(caught.value)


def test_the_safe_state_sends_every_setting_even_when_every_reply_is_lost(scripted):
    lost = [(b"MENA 0\n", b""), (b"*ESR?\n", None)]
    lost += [(b"OFFS 0\n", b""), (b"*ESR?\n", None), (b"AMPL 0.01VP\n", b""), (b"*ESR?\n", None)]
    with pytest.raises(SafeStateError, match="; AMPL minimum: no complete reply"):
        generator(scripted(lost)).safe_state()


def test_close_and_with_block_reach_the_safe_state_and_close_the_port(scripted):
    script = [*setting(b"MENA 0"), *setting(b"OFFS 0"), *setting(b"AMPL 0.01VP")]
    port = scripted(script)
    with generator(port):
        pass
    assert port.closed


def test_vpp_of_converts_sine_amplitudes():
    assert vpp_of(1.0, AmplitudeUnit.VPP) == 1.0
    assert vpp_of(1.0, AmplitudeUnit.VRMS) == pytest.approx(2 * math.sqrt(2))
    assert vpp_of(10.0, AmplitudeUnit.DBM) == pytest.approx(2 * math.sqrt(2) * math.sqrt(0.5))


# -- reply parsers -----------------------------------------------------------------------


@given(st.binary(max_size=24))
def test_parse_esr_gives_a_byte_or_a_protocol_error(raw):
    try:
        value = parse_esr(raw, "generator")
    except ProtocolError as error:
        assert error.raw == raw
    else:
        assert 0 <= value <= 255


@given(st.binary(max_size=24))
def test_parse_amplitude_gives_a_value_and_unit_or_a_protocol_error(raw):
    try:
        value, unit = parse_amplitude(raw, "generator")
    except ProtocolError as error:
        assert error.raw == raw
    else:
        assert math.isfinite(value) and unit in AmplitudeUnit


@given(st.floats(min_value=-100, max_value=100), st.sampled_from(list(AmplitudeUnit)))
def test_parse_amplitude_reads_what_the_instrument_writes(value, unit):
    raw = f"{value:.4g}{unit.value}".encode()
    assert parse_amplitude(raw, "generator") == (float(f"{value:.4g}"), unit)


@given(st.binary(max_size=60))
def test_parse_identity_gives_text_or_a_protocol_error(raw):
    try:
        text = parse_identity(raw, "generator", "DS345")
    except ProtocolError as error:
        assert error.raw == raw
    else:
        assert text.split(",")[1] == "DS345"


@pytest.mark.parametrize("raw", [b"1.2", b"VP", b"1.2XX", b"inf VP", b"1.2 VPP"])
def test_parse_amplitude_refuses_malformed_replies(raw):
    with pytest.raises(ProtocolError):
        parse_amplitude(raw, "generator")
