"""The 33500 simulator's SCPI surface beyond the driver's: bytes by hand from the 33500 guide,
IEEE 488.2 and SCPI 1999, the world's generator as truth where the world plays it."""

import math

import pytest

from sim_backends.config import GeneratorSettings, RigSettings
from sim_backends.keysight_sim import Keysight33500Simulator
from sim_backends.world import World

NO_ERROR = b'+0,"No error"\n'


@pytest.fixture
def world() -> World:
    """A world whose generator takes the 33500's range at a high-impedance load."""
    limits = GeneratorSettings(min_amplitude=0.002, max_amplitude=20.0, max_offset=10.0)
    return World(RigSettings(generator=limits))


@pytest.fixture
def simulator(world) -> Keysight33500Simulator:
    return Keysight33500Simulator(world)


def ask(simulator, text: str) -> str:
    """The reply to ``text`` (LF added and removed)."""
    return simulator.feed(text.encode() + b"\n").decode().removesuffix("\n")


def errors(simulator) -> list[str]:
    """The error queue, read out."""
    found = []
    while (entry := ask(simulator, "SYST:ERR?")) != '+0,"No error"':
        found.append(entry)
    return found


@pytest.mark.parametrize(
    ("setting", "query", "value"),
    [
        ("FREQ 1 KHZ", "FREQ?", 1e3),
        ("FREQ 2.5KHZ", "FREQ?", 2.5e3),
        ("FREQ 1 MHZ", "FREQ?", 1e6),  # MHZ is mega (IEEE 488.2's exception)
        ("FREQ 1 MAHZ", "FREQ?", 1e6),
        ("FREQ 5 KHZZ", None, None),  # an unknown suffix
        ("VOLT 200 MV", "VOLT?", 0.2),
        ("VOLT 2 VPP", "VOLT?", 2.0),
        ("VOLT 300 MVPP", "VOLT?", 0.3),
        ("VOLT:OFFS -250 MV", "VOLT:OFFS?", -0.25),
        ("FUNC:PULS:WIDT 20 US", "FUNC:PULS:WIDT?", 20e-6),
        ("BURS:INT:PER 5 MS", "BURS:INT:PER?", 5e-3),
        ("FREQ MAX", "FREQ?", 20e6),
        ("FREQ MIN", "FREQ?", 1e-6),
        ("FREQ DEF", "FREQ?", 1e3),
        ("PHAS 90 DEG", "PHAS?", 90.0),
    ],
)
def test_numbers_take_si_suffixes_min_max_and_def(simulator, setting, query, value):
    ask(simulator, setting)
    if query is None:
        assert errors(simulator) == ['-131,"Invalid suffix"']
        return
    assert float(ask(simulator, query)) == pytest.approx(value, rel=1e-12)
    assert errors(simulator) == []


def test_a_suffix_where_none_is_taken_and_a_wrong_unit_are_errors(simulator):
    ask(simulator, "FUNC:SQU:DCYC 20 HZ")
    ask(simulator, "FREQ 10 V")
    assert errors(simulator) == ['-138,"Suffix not allowed"', '-131,"Invalid suffix"']


def test_an_amplitude_suffix_overrides_the_unit_for_that_command(simulator, world):
    ask(simulator, "OUTP:LOAD INF;:OUTP ON;:VOLT:UNIT VRMS;:VOLT 2 VPP")
    assert world.generator.amplitude == pytest.approx(2.0)
    assert float(ask(simulator, "VOLT?")) == pytest.approx(2.0 / (2.0 * math.sqrt(2.0)))
    assert ask(simulator, "VOLT:UNIT?") == "VRMS"


def test_high_and_low_levels_set_amplitude_and_offset_and_the_world_follows(simulator, world):
    ask(simulator, "OUTP:LOAD INF;:OUTP ON")
    ask(simulator, "VOLT:HIGH 1.5")  # low stays at -0.05 V (100 mVpp about 0 V)
    ask(simulator, "VOLT:LOW -0.5")
    assert (world.generator.amplitude, world.generator.offset) == (2.0, 0.5)
    assert ask(simulator, "VOLT?;VOLT:OFFS?;HIGH?;LOW?") == (
        "+2.00000000000000E+00;+5.00000000000000E-01;+1.50000000000000E+00;-5.00000000000000E-01"
    )
    ask(simulator, "VOLT:LOW 2")  # above the high level
    assert errors(simulator) == ['-221,"Settings conflict"']
    assert world.generator.offset == 0.5


def test_apply_sets_the_waveform_turns_the_output_on_and_reads_back(simulator, world):
    ask(simulator, "OUTP:LOAD INF")
    ask(simulator, "APPL:SIN 10.4, 2.0, 0.25")
    generator = world.generator
    assert (generator.frequency, generator.amplitude, generator.offset) == (10.4, 2.0, 0.25)
    assert ask(simulator, "APPL?;OUTP?") == (
        '"SIN +1.04000000000000E+01,+2.00000000000000E+00,+2.50000000000000E-01";1'
    )
    ask(simulator, "FUNC:SQU:DCYC 20;:APPLy:SQUare 5 KHZ")
    assert ask(simulator, "FUNC?;FUNC:SQU:DCYC?") == "SQU;+5.00000000000000E+01"
    assert (generator.frequency, generator.amplitude) == (5e3, 0.1)  # omitted: DEF
    ask(simulator, "APPL:SIN DEF,DEF,DEF")
    assert (generator.frequency, generator.amplitude, generator.offset) == (1e3, 0.1, 0.0)
    ask(simulator, "APPL:SIN 1,2,3,4")
    assert errors(simulator) == ['-108,"Parameter not allowed"']


def test_phase_duty_cycle_symmetry_and_their_ranges(simulator):
    for setting, query, reply in (
        ("PHAS -360", "PHAS?", -360.0),
        ("PHAS:SYNC", "PHAS?", -360.0),
        ("FUNC:SQU:DCYC 0.01", "FUNC:SQU:DCYC?", 0.01),
        ("FUNC:RAMP:SYMM 0", "FUNC:RAMP:SYMM?", 0.0),
    ):
        ask(simulator, setting)
        assert float(ask(simulator, query)) == reply
    for bad in ("PHAS 361", "FUNC:SQU:DCYC 100", "FUNC:RAMP:SYMM 101", "PHAS:SYNC 1"):
        ask(simulator, bad)
    assert errors(simulator) == ['-222,"Data out of range"'] * 3 + ['-108,"Parameter not allowed"']


def test_pulse_width_duty_cycle_and_period_are_one_parameter(simulator):
    ask(simulator, "FUNC PULS;FUNC:PULS:PER 1 MS;WIDT 250 US")  # a relative path: FUNC:PULS:
    assert float(ask(simulator, "FUNC:PULS:DCYC?")) == pytest.approx(25.0)
    assert float(ask(simulator, "FREQ?")) == pytest.approx(1e3)
    ask(simulator, "FREQ 2 KHZ")  # the width is held (FUNC:PULS:HOLD WIDT)
    assert float(ask(simulator, "FUNC:PULS:DCYC?")) == pytest.approx(50.0)
    ask(simulator, "FUNC:PULS:HOLD DCYC;:FREQ 1 KHZ")  # now the duty cycle is held
    assert float(ask(simulator, "FUNC:PULS:WIDT?")) == pytest.approx(500e-6)
    ask(simulator, "FUNC:PULS:WIDT 1 MS")  # as long as the period: no room for the edges
    assert errors(simulator) == ['-221,"Settings conflict"']
    ask(simulator, "FUNC:PULS:TRAN 20 NS")
    assert ask(simulator, "FUNC:PULS:TRAN:LEAD?;TRA?") == (
        "+2.00000000000000E-08;+2.00000000000000E-08"
    )
    ask(simulator, "FUNC:PULS:TRAN 5 NS")
    assert errors(simulator) == ['-222,"Data out of range"']


def test_burst_settings_are_kept_but_a_burst_is_not_modelled(simulator, world):
    ask(simulator, "BURS:MODE GAT;NCYC INF;PHAS 45;GATE:POL INV;:BURS:INT:PER 1 S")
    assert ask(simulator, "BURS:MODE?;NCYC?;INT:PER?;:BURS:PHAS?;GATE:POL?") == (
        "GAT;+9.90000000000000E+37;+1.00000000000000E+00;+4.50000000000000E+01;INV"
    )
    ask(simulator, "BURS:NCYC 0;:BURS:STAT ON")
    assert errors(simulator) == ['-222,"Data out of range"', '-241,"Hardware missing"']
    assert ask(simulator, "BURS:STAT?") == "0"
    assert world.generator.sweep is None


def test_sweep_centre_span_and_a_hold_time_the_world_cannot_play(simulator, world):
    ask(simulator, "FREQ:STAR 10;STOP 30")
    ask(simulator, "FREQ:CENT 50")
    assert ask(simulator, "FREQ:STAR?;STOP?;CENT?;SPAN?") == (
        "+4.00000000000000E+01;+6.00000000000000E+01;+5.00000000000000E+01;+2.00000000000000E+01"
    )
    ask(simulator, "FREQ:SPAN 40")
    assert ask(simulator, "FREQ:STAR?;STOP?") == "+3.00000000000000E+01;+7.00000000000000E+01"
    ask(simulator, "SWE:HTIM 2;RTIM 0.5")
    assert ask(simulator, "SWE:HTIM?;RTIM?") == "+2.00000000000000E+00;+5.00000000000000E-01"
    ask(simulator, "SWE:STAT ON")
    assert errors(simulator) == ['-241,"Hardware missing"']
    ask(simulator, "SWE:HTIM 0;RTIM 0;STAT ON")
    assert (world.generator.sweep.start, world.generator.sweep.stop) == (30.0, 70.0)


def test_the_common_commands_and_the_status_registers(simulator):
    assert ask(simulator, "*ESR?") == "+128"  # power on
    assert ask(simulator, "*ESR?;*STB?;*TST?;*OPT?;SYST:VERS?") == "+0;+0;+0;0;1999.0"
    ask(simulator, "*ESE 60;*SRE 36")  # command, execution, device and query errors
    ask(simulator, "BOGUS")
    assert ask(simulator, "*ESE?;*SRE?;*STB?") == "+60;+36;+100"  # 4 + 32 + 64
    assert ask(simulator, "SYST:ERR?") == '-113,"Undefined header"'
    assert ask(simulator, "*ESR?;*STB?") == "+32;+0"
    ask(simulator, "*OPC;*WAI")
    assert ask(simulator, "*ESR?;*OPC?") == "+1;1"
    ask(simulator, "FREQ 0;*CLS")
    assert ask(simulator, "*ESR?;SYST:ERR?") == '+0;+0,"No error"'
    ask(simulator, "*PSC 0")
    assert ask(simulator, "*PSC?") == "0"


def test_saved_states_are_recalled_and_an_empty_location_is_an_error(simulator, world):
    ask(simulator, "OUTP:LOAD INF;:FREQ 10.4;:VOLT 2;:OUTP ON;:*SAV 3;:*RST")
    assert world.generator.frequency == 1e3
    ask(simulator, "*RCL 3")
    assert (world.generator.frequency, world.generator.amplitude) == (10.4, 2.0)
    ask(simulator, "*RCL 4;*SAV 5")
    assert errors(simulator) == ['-256,"File name not found"', '-222,"Data out of range"']


def test_display_text_with_separators_beep_and_trigger_output(simulator):
    ask(simulator, "DISP:TEXT 'ring; at rest'")
    assert ask(simulator, "DISP:TEXT?") == '"ring; at rest"'
    ask(simulator, "DISP:TEXT:CLE;:SYST:BEEP;:OUTP:TRIG ON;:OUTP:TRIG:SLOP NEG")
    assert ask(simulator, "DISP:TEXT?;:OUTP:TRIG?;:OUTP:TRIG:SLOP?") == '"";1;NEG'
    assert errors(simulator) == []


def test_arbitrary_waveforms_download_select_and_clear(simulator):
    ask(simulator, "DATA:ARB ramp8, " + ", ".join(str(k / 8) for k in range(-4, 4)))
    ask(simulator, "DATA:ARB:DAC steps, " + ", ".join(["-32767", "0", "32767", "0"] * 2))
    assert ask(simulator, "DATA:VOL:CAT?") == '"ramp8","steps"'
    ask(simulator, "FUNC:ARB steps;ARB:SRAT 1e3")
    assert ask(simulator, "FUNC:ARB?;ARB:SRAT?") == '"steps";+1.00000000000000E+03'
    for bad in (
        "DATA:ARB ramp8, " + ", ".join(["0"] * 8),  # the name is taken
        "DATA:ARB short, 0, 0",  # fewer than 8 points
        "DATA:ARB:DAC big, " + ", ".join(["40000"] * 8),
        "FUNC:ARB missing",
    ):
        ask(simulator, bad)
    assert errors(simulator) == [
        '-221,"Settings conflict"',
        '-222,"Data out of range"',
        '-222,"Data out of range"',
        '-256,"File name not found"',
    ]
    ask(simulator, "DATA:VOL:CLE")
    assert ask(simulator, "DATA:VOL:CAT?;:FUNC:ARB?") == '"";"INT:\\BUILTIN\\EXP_RISE.ARB"'


def test_a_second_channel_is_out_of_range_on_a_33511b(simulator):
    ask(simulator, "SOUR2:FREQ 10;:OUTP2 ON;:SOUR1:FREQ 20")
    assert errors(simulator) == ['-114,"Header suffix out of range"'] * 2
    assert ask(simulator, "FREQ?;:OUTP1?") == "+2.00000000000000E+01;0"
