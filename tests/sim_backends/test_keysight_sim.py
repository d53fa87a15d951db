"""The Keysight 33500 byte simulator: SCPI bytes in, replies out, the world's generator as truth.

The bytes are written by hand from the 33500 Series guide, not by the driver; one test at
the end runs the real driver against the simulator served on a pseudo-terminal.
"""

import math
import threading

import pytest

from drivers.interfaces import ProtocolError
from drivers.keysight_33500 import Keysight33500
from sim_backends.config import GeneratorSettings, RigSettings
from sim_backends.keysight_sim import Keysight33500Simulator, Keysight33500Wire
from sim_backends.serve import PtyServer, TcpServer
from sim_backends.world import SweepKind, World

NO_ERROR = b'+0,"No error"\n'


@pytest.fixture
def wide_world() -> World:
    """A world whose generator takes the 33500's range at a high-impedance load."""
    limits = GeneratorSettings(min_amplitude=0.002, max_amplitude=20.0, max_offset=10.0)
    return World(RigSettings(generator=limits))


def test_identity_and_the_power_on_state_output_off(wide_world):
    simulator = Keysight33500Simulator(wide_world)
    assert simulator.feed(b"*IDN?\n") == b"Keysight Technologies,33511B,MY00000000,sim\n"
    replies = simulator.feed(b"OUTP?;FREQ?;VOLT?;:VOLT:OFFS?;:OUTP:LOAD?;:FUNC?\n")
    assert replies == (
        b"0;+1.00000000000000E+03;+1.00000000000000E-01;+0.00000000000000E+00;"
        b"+5.00000000000000E+01;SIN\n"
    )
    assert simulator.feed(b"SYST:ERR?\n") == NO_ERROR


def test_a_sine_at_a_high_impedance_load_reaches_the_world_when_the_output_is_on(wide_world):
    simulator = Keysight33500Simulator(wide_world)
    generator = wide_world.generator
    assert simulator.feed(b"OUTP:LOAD INF\nFREQ 10.4\nVOLT 2\nVOLT:OFFS 0.5\n") == b""
    assert (generator.frequency, generator.amplitude, generator.offset) == (10.4, 0.002, 0.0)
    simulator.feed(b"OUTP ON\n")
    assert (generator.amplitude, generator.offset) == (2.0, 0.5)
    simulator.feed(b"OUTP OFF\n")
    assert (generator.amplitude, generator.offset) == (0.002, 0.0)
    assert simulator.feed(b"SYST:ERR?\n") == NO_ERROR


def test_into_50_ohm_the_world_gets_twice_the_shown_voltage(wide_world):
    simulator = Keysight33500Simulator(wide_world)
    simulator.feed(b"OUTP:LOAD 50\nVOLT 1\nVOLT:OFFS 0.25\nOUTP ON\n")
    assert (wide_world.generator.amplitude, wide_world.generator.offset) == (2.0, 0.5)
    simulator.feed(b"OUTP:LOAD INF\n")  # the shown values double, the output stays
    assert simulator.feed(b"VOLT?;VOLT:OFFS?\n") == b"+2.00000000000000E+00;+5.00000000000000E-01\n"
    assert wide_world.generator.amplitude == 2.0


def test_long_and_short_forms_in_any_case_and_the_optional_nodes(wide_world):
    simulator = Keysight33500Simulator(wide_world)
    simulator.feed(b"output:load infinity\nSOURce1:FREQuency:CW 12.5\nOUTPut:STATe ON\n")
    simulator.feed(b"voltage:level:immediate:amplitude 3\nVOLTage:OFFSet -1\n")
    generator = wide_world.generator
    assert (generator.frequency, generator.amplitude, generator.offset) == (12.5, 3.0, -1.0)
    assert simulator.feed(b"syst:err:next?\n") == NO_ERROR


def test_rms_amplitudes_are_converted_as_for_a_sine(wide_world):
    simulator = Keysight33500Simulator(wide_world)
    simulator.feed(b"OUTP:LOAD INF\nOUTP ON\nVOLT:UNIT VRMS\nVOLT 1\n")
    assert wide_world.generator.amplitude == pytest.approx(2 * math.sqrt(2))
    assert simulator.feed(b"VOLT?;VOLT:UNIT?\n") == b"+1.00000000000000E+00;VRMS\n"


def test_a_relative_header_continues_the_path_after_a_semicolon(wide_world):
    simulator = Keysight33500Simulator(wide_world)
    simulator.feed(b"FREQ:STAR 10;STOP 20\n")
    simulator.feed(b"VOLT 1;OFFS 0.1\n")  # VOLT is a leaf at the root: OFFS alone is not a header
    assert simulator.feed(b"SYST:ERR?\n") == b'-113,"Undefined header"\n'
    assert simulator.feed(b"FREQ:STAR?;STOP?\n") == b"+1.00000000000000E+01;+2.00000000000000E+01\n"
    assert simulator.feed(b"SYST:ERR?\n") == NO_ERROR


def test_a_single_log_sweep_waits_for_the_bus_trigger(wide_world):
    simulator = Keysight33500Simulator(wide_world)
    commands = b"FREQ:STAR 5\nFREQ:STOP 50\nSWE:SPAC LOG\nSWE:TIME 4\nTRIG:SOUR BUS\nSWE:STAT ON\n"
    assert simulator.feed(commands) == b""
    sweep = wide_world.generator.sweep
    assert (sweep.kind, sweep.start, sweep.stop, sweep.period) == (SweepKind.LOG, 5.0, 50.0, 4.0)
    assert not sweep.continuous and wide_world.generator.sweep_done
    simulator.feed(b"*TRG\n")
    assert not wide_world.generator.sweep_done
    simulator.feed(b"SWE:STAT OFF\n")
    assert wide_world.generator.sweep is None
    assert simulator.feed(b"SYST:ERR?\n") == NO_ERROR


def test_the_immediate_trigger_repeats_the_sweep(wide_world):
    simulator = Keysight33500Simulator(wide_world)
    simulator.feed(b"FREQ:STAR 1;STOP 2\nSWE:TIME 0.5\nTRIG:SOUR IMM\nSWE:STAT ON\n")
    assert wide_world.generator.sweep.continuous
    assert wide_world.generator.sweep.period == 0.5


@pytest.mark.parametrize(
    ("commands", "error"),
    [
        (b"BOGUS 1\n", b'-113,"Undefined header"'),
        (b"FREQU 10\n", b'-113,"Undefined header"'),  # neither short nor long form
        (b"SOUR2:FREQ 10\n", b'-114,"Header suffix out of range"'),  # one channel only
        (b"*IDN\n", b'-113,"Undefined header"'),
        (b"*TRG?\n", b'-113,"Undefined header"'),
        (b"FREQ 30e6\n", b'-222,"Data out of range"'),
        (b"FREQ 0\n", b'-222,"Data out of range"'),
        (b"VOLT 10.5\n", b'-222,"Data out of range"'),  # into 50 ohm, the power-on load
        (b"VOLT 0.0005\n", b'-222,"Data out of range"'),
        (b"VOLT:OFFS 6\n", b'-222,"Data out of range"'),
        (b"VOLT 8\nVOLT:OFFS 2\n", b'-221,"Settings conflict"'),
        (b"SWE:TIME 0.0001\n", b'-222,"Data out of range"'),
        (b"OUTP:LOAD 0.5\n", b'-222,"Data out of range"'),
        (b"FREQ ten\n", b'-104,"Data type error"'),
        (b"FREQ\n", b'-109,"Missing parameter"'),
        (b"FUNC WOBBLE\n", b'-224,"Illegal parameter value"'),
        (b"*TRG\n", b'-211,"Trigger ignored"'),
        (b"OUTP:LOAD INF\nVOLT:UNIT DBM\n", b'-221,"Settings conflict"'),
        (b"TRIG:SOUR EXT\nSWE:STAT ON\n", b'-241,"Hardware missing"'),  # not modelled
        (b"FREQ\xff 1\n", b'-102,"Syntax error"'),
    ],
)
def test_errors_go_to_the_queue_and_change_nothing(wide_world, commands, error):
    simulator = Keysight33500Simulator(wide_world)
    generator = wide_world.generator
    before = (generator.frequency, generator.amplitude, generator.offset, generator.sweep)
    assert simulator.feed(commands) == b""
    assert simulator.feed(b"SYST:ERR?\n") == error + b"\n"
    assert simulator.feed(b"SYST:ERR?\n") == NO_ERROR
    assert (generator.frequency, generator.amplitude, generator.offset, generator.sweep) == before


def test_the_queue_is_first_in_first_out_overflows_and_clears(wide_world):
    simulator = Keysight33500Simulator(wide_world, Keysight33500Wire(queue_length=3))
    simulator.feed(b"BOGUS\nFREQ 0\nFREQ ten\nFUNC WOBBLE\n")
    replies = simulator.feed(b"SYST:ERR?\nSYST:ERR?\nSYST:ERR?\nSYST:ERR?\n")
    assert replies == (
        b'-113,"Undefined header"\n-222,"Data out of range"\n-350,"Queue overflow"\n' + NO_ERROR
    )
    simulator.feed(b"BOGUS\n*CLS\n")
    assert simulator.feed(b"SYST:ERR?\n") == NO_ERROR


def test_min_and_max_parameters_and_queries(wide_world):
    simulator = Keysight33500Simulator(wide_world)
    assert (
        simulator.feed(b"VOLT? MIN;VOLT? MAX\n") == b"+1.00000000000000E-03;+1.00000000000000E+01\n"
    )
    simulator.feed(b"OUTP:LOAD INF\nVOLT MIN\n")
    assert simulator.feed(b"VOLT?\n") == b"+2.00000000000000E-03\n"


def test_the_reset_restores_the_power_on_state(wide_world):
    simulator = Keysight33500Simulator(wide_world)
    simulator.feed(b"OUTP:LOAD INF\nVOLT 5\nOUTP ON\n*RST\n")
    assert simulator.feed(b"OUTP?;VOLT?\n") == b"0;+1.00000000000000E-01\n"
    assert wide_world.generator.amplitude == 0.002


@pytest.mark.parametrize("server", [PtyServer, TcpServer])
def test_the_driver_on_the_served_simulator_sets_the_worlds_sine(wide_world, server):
    link = server("generator", Keysight33500Simulator(wide_world), threading.RLock())
    link.start()
    try:
        with Keysight33500.open(link.address) as generator:
            generator.sine(10.4, 2.0, 0.25)
            world = wide_world.generator
            assert (world.frequency, world.amplitude, world.offset) == (10.4, 2.0, 0.25)
        assert (world.amplitude, world.offset) == (0.002, 0.0)  # closed: the safe state
    finally:
        link.stop()


def test_the_driver_refuses_a_simulator_that_is_another_model(wide_world):
    wire = Keysight33500Wire(identity="Keysight Technologies,34461A,MY1,A.02")
    link = TcpServer("generator", Keysight33500Simulator(wide_world, wire), threading.RLock())
    link.start()
    try:
        with pytest.raises(ProtocolError, match="model with 335"):
            Keysight33500.open(link.address)
    finally:
        link.stop()
