"""The DS345 byte simulator: wire bytes in, reply bytes out, the world's generator as truth."""

import math

import pytest

from drivers.srs_ds345 import DS345Settings
from sim_backends.ds345_sim import DS345Simulator
from sim_backends.world import SweepKind


def test_identity_settings_and_queries_in_wire_units(world):
    simulator = DS345Simulator(world)
    assert simulator.feed(b"*IDN?\n") == b"StanfordResearchSystems,DS345,00000,sim\r\n"
    assert simulator.feed(b"FREQ 10.4\nAMPL 2VP\nOFFS 0.5\n") == b""
    generator = world.generator
    assert (generator.frequency, generator.amplitude, generator.offset) == (10.4, 2.0, 0.5)
    assert simulator.feed(b"freq?;AMPL?\r\nOFFS?\n*ESR?\n") == b"10.4\r\n2VP\r\n0.5\r\n0\r\n"


def test_rms_and_dbm_amplitudes_are_converted_as_for_a_sine(world):
    simulator = DS345Simulator(world)
    simulator.feed(b"AMPL 1VR\n")
    assert world.generator.amplitude == pytest.approx(2 * math.sqrt(2))
    simulator.feed(b"AMPL 10DB\n")  # 10 mW into 50 ohm: 0.7071 V RMS
    assert world.generator.amplitude == pytest.approx(2.0, rel=1e-12)


@pytest.mark.parametrize(
    ("commands", "status"),
    [
        (b"FREQ 40e6\n", 16),  # above the settings' 30.2 MHz
        (b"AMPL 20VP\n", 16),
        (b"AMPL 8VP\nOFFS 2\n", 16),  # 2 V + 4 V peak exceeds 5 V
        (b"FUNC 1\n", 16),  # only the sine is modelled
        (b"*TRG\n", 16),  # no single sweep set up
        (b"MTYP 2\nMENA 1\n", 16),  # AM is not modelled
        (b"FREQ ten\n", 32),
        (b"BOGUS 1\n", 32),
        (b"*IDN? 3\n", 32),
        (b"FREQ\xff\n", 32),
    ],
)
def test_errors_set_the_execution_or_command_bit_and_esr_clears(world, commands, status):
    simulator = DS345Simulator(world)
    before = (world.generator.frequency, world.generator.amplitude, world.generator.offset)
    assert simulator.feed(commands) == b""
    assert simulator.feed(b"*ESR?\n") == f"{status}\r\n".encode()
    assert simulator.feed(b"*ESR?\n") == b"0\r\n"
    assert not world.generator.sweep
    if status == 32:
        assert (world.generator.frequency, world.generator.amplitude) == before[:2]


def test_esr_bit_query_reads_and_clears_one_bit(world):
    simulator = DS345Simulator(world)
    simulator.feed(b"BOGUS\nFREQ 1e9\n")
    assert simulator.feed(b"*ESR? 5\n*ESR? 5\n*ESR? 4\n") == b"1\r\n0\r\n1\r\n"


def test_a_single_sweep_waits_for_the_trigger_and_reports_done(world):
    simulator = DS345Simulator(world)
    simulator.feed(b"MTYP 1\nSTFR 5\nSPFR 20\nRATE 0.123\nTSRC 0\nMENA 1\n")
    assert simulator.feed(b"RATE?\n*ESR?\n") == b"0.12\r\n0\r\n"
    sweep = world.generator.sweep
    assert (sweep.kind, sweep.start, sweep.stop, sweep.continuous) == (
        SweepKind.LOG,
        5.0,
        20.0,
        False,
    )
    simulator.feed(b"*TRG\n")
    assert simulator.feed(b"*STB?\n") == b"2\r\n"  # modulation on, sweep running
    world.advance(1.0 / 0.12 + 0.01)
    assert simulator.feed(b"*STB?\n") == b"3\r\n"
    simulator.feed(b"MENA 0\n")
    assert world.generator.sweep is None


def test_reset_gives_the_safe_state(world):
    simulator = DS345Simulator(world)
    simulator.feed(b"AMPL 3VP\nOFFS 1\nMENA 1\nTSRC 1\n*RST\n")
    generator = world.generator
    assert (generator.amplitude, generator.offset, generator.sweep) == (0.01, 0.0, None)
    assert simulator.feed(b"TSRC?\nMENA?\n") == b"0\r\n0\r\n"


def test_changed_ranges_apply_to_the_simulator(world):
    simulator = DS345Simulator(world, DS345Settings(max_frequency=100.0))
    simulator.feed(b"FREQ 200\n")
    assert simulator.feed(b"*ESR?\n") == b"16\r\n"
    assert world.generator.frequency == 1000.0
