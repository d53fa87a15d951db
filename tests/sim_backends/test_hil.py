"""Hardware in the loop, headless: the real drivers over pseudo-terminals against the simulators.

The world is driven as fast as possible by the test (no runner, no real-time sleeping);
the world's state is the truth the drivers' readings are checked against.
"""

import dataclasses
import math

import numpy as np
import pytest

from drivers.aerosmith_1291br import Aerosmith1291BR, AerosmithSettings
from drivers.interfaces import CommandRejected
from drivers.srs_ds345 import DS345
from sim_backends.config import GeneratorSettings, RigSettings
from sim_backends.faults import FaultableDAQ
from sim_backends.serve import serve_rig
from sim_backends.world import World


def table_settings(timeout=2.0):
    settings = AerosmithSettings()
    return dataclasses.replace(settings, line=dataclasses.replace(settings.line, timeout=timeout))


@pytest.fixture
def served():
    """A factory: the world served on pseudo-terminals, no runner; stopped at the end."""
    rigs = []

    def serve(world):
        context = serve_rig(world, speed=None)
        rigs.append(context)
        return context.__enter__()

    yield serve
    for context in rigs:
        context.__exit__(None, None, None)


def lock_in(daq, rig, frequency, settle, measure):
    """Complex amplitude (m) of each probe channel at ``frequency`` Hz, read through the DAQ."""
    with rig.lock:
        daq.start()
        blocks = [daq.read_block() for _ in range(round((settle + measure) * daq.rate / 100))]
        daq.stop()
    blocks = blocks[round(settle * daq.rate / 100) :]
    data = np.vstack([block.data for block in blocks])
    times = (blocks[0].start_index + np.arange(len(data))) / daq.rate
    phase = 2 * math.pi * frequency * times
    basis = np.column_stack([np.cos(phase), np.sin(phase), np.ones_like(phase)])
    (cosine, sine, _), *_ = np.linalg.lstsq(basis, data[:, :2], rcond=None)
    return cosine - 1j * sine


def test_the_thesis_start_up_check_through_the_1291br_driver(served):
    world = World()
    rig = served(world)
    with Aerosmith1291BR.open(rig.addresses["rate_table"], table_settings()) as table:
        table.servo_on()
        table.set_max_rate(math.radians(500))
        table.set_profile_velocity(math.radians(90))
        table.set_acceleration(math.radians(180))
        first = table.position()
        table.move_relative(math.pi)
        rig.advance(4.0)
        second = table.position()
        assert math.degrees(second - first) == pytest.approx(180.0, abs=1e-4)
        assert second == pytest.approx(world.table.status().position % (2 * math.pi), abs=1e-6)
        table.move_relative(math.radians(10))
        rig.advance(1.0)
        assert math.degrees(table.position()) == pytest.approx(190.0, abs=1e-4)
        table.jog(2 * math.pi)
        rig.advance(3.0)
        assert table.rate() == pytest.approx(world.table.status().rate, abs=1e-6)
        assert world.table.status().rate == pytest.approx(2 * math.pi)
        table.stop()
        rig.advance(3.0)
        status = table.status()
        assert not status.moving and status.rate == 0.0
        sent = [exchange.sent for exchange in table.transport.transcript]
    check = b"SRV1 MXV500 VEL90 ACL180 PPO DIR1 RMO180 PPO DIR1 RMO10 PPO DIR1 JOG360 PVE STO"
    assert sent[:15] == [command + b"\r" for command in check.split()]


def test_a_command_the_controller_refuses_is_the_drivers_command_rejected(served):
    world = World()
    rig = served(world)
    with Aerosmith1291BR.open(rig.addresses["rate_table"], table_settings()) as table:
        table.servo_on()
        world.table.servo_off()  # the servo switch turned off at the controller
        with pytest.raises(CommandRejected) as refused:
            table.jog(1.0)
        assert refused.value.raw == b"?\r\n"
        assert table.transport.transcript[-1].sent == b"STO\r"  # the driver stopped the table
    assert world.table.status().rate == 0.0


def test_the_ds345_driver_refused_amplitude_comes_back_from_esr(served):
    world = World(RigSettings(generator=GeneratorSettings(max_amplitude=5.0)))
    rig = served(world)
    with DS345.open(rig.addresses["generator"]) as generator:
        assert generator.identify().startswith("StanfordResearchSystems,DS345,")
        with pytest.raises(CommandRejected) as refused:
            generator.sine(10.0, 8.0)
        assert refused.value.raw == b"16"
        assert "an execution error" in str(refused.value)
        generator.sine(10.0, 4.0, 0.5)
        assert (world.generator.frequency, world.generator.amplitude) == (10.0, 4.0)
        assert generator.amplitude() == (4.0, "VP") and generator.offset() == 0.5
    assert world.generator.amplitude == 0.01  # closing set the safe state


def test_a_sine_at_the_natural_frequency_moves_the_anti_node_far_more_than_the_node(served):
    world = World()
    rig = served(world)
    frequency = world.truth().natural_frequencies_hz[0]
    daq = FaultableDAQ(world)
    with DS345.open(rig.addresses["generator"]) as generator:
        generator.sine(frequency, 1.0)
        antinode, node = np.abs(lock_in(daq, rig, frequency, 30.0, 10.0))
    assert antinode > 100 * node
    assert antinode > 1e-5  # m: 0.1 mm order at resonance for 1 Vpp


def test_rotation_through_the_drivers_transfers_vibration_to_the_node(served, quiet_settings):
    world = World(quiet_settings(damping_ratio=0.02))
    rig = served(world)
    daq, frequency, rate = FaultableDAQ(world), 10.4, 2.0
    with (
        Aerosmith1291BR.open(rig.addresses["rate_table"], table_settings()) as table,
        DS345.open(rig.addresses["generator"]) as generator,
    ):
        generator.sine(frequency, 1.0)
        at_rest = lock_in(daq, rig, frequency, 12.0, 4.0)
        table.servo_on()
        table.jog(rate)
        spinning = lock_in(daq, rig, frequency, 12.0, 4.0)
    receptance = world.ring.system(rate).receptance(2 * math.pi * frequency)
    expected = abs(receptance[1, 0] / receptance[0, 0])
    assert abs(at_rest[1] / at_rest[0]) < 1e-3 * expected
    assert abs(spinning[1] / spinning[0]) == pytest.approx(expected, rel=1e-3)
