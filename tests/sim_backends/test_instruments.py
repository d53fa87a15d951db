"""The simulated DAQ and shaker satisfy the driver interfaces and read the world gap-free."""

import math

import numpy as np
import pytest

from drivers.interfaces import (
    DAQ,
    Channel,
    DataLossError,
    InterlockError,
    LimitError,
    Shaker,
    ShakerMode,
)
from labgyro.errors import InputError
from sim_backends.config import ProbeSettings, RigSettings
from sim_backends.daq_sim import SimulatedDAQ
from sim_backends.shaker_sim import SimulatedShaker
from sim_backends.world import World

PROBES = (
    ProbeSettings("antinode", 0.0, sensitivity=8e3, offset=0.3, noise=2e-3),
    ProbeSettings("node", math.pi / 4, sensitivity=1.2e4, offset=-0.1, noise=2e-3),
)


def world():
    rig = World(RigSettings(probes=PROBES, seed=5))
    rig.generator.sine(10.4, 2.0)
    return rig


def test_simulated_instruments_satisfy_the_interfaces():
    rig = world()
    assert isinstance(SimulatedDAQ(rig), DAQ)
    assert isinstance(SimulatedShaker(rig), Shaker)


def test_daq_blocks_are_gap_free_and_calibrated_from_the_world_volts():
    daq = SimulatedDAQ(world(), samples_per_block=64)
    daq.start()
    blocks = [daq.read_block() for _ in range(10)]
    assert [b.start_index for b in blocks[1:]] == [b.next_index for b in blocks[:-1]]
    assert blocks[0].start_index == 0 and blocks[0].rate == 1000.0
    assert blocks[0].units == ("m", "m", "V")
    reference = world().advance_samples(640).volts
    data = np.vstack([b.data for b in blocks])
    np.testing.assert_allclose(data[:, 0] * 8e3 + 0.3, reference[:, 0], rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(data[:, 1] * 1.2e4 - 0.1, reference[:, 1], rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(data[:, 2], reference[:, 2], rtol=0, atol=1e-12)


def test_a_restarted_acquisition_counts_from_zero_at_the_worlds_next_sample():
    rig = world()
    daq = SimulatedDAQ(rig, samples_per_block=10)
    daq.start()
    daq.read_block()
    daq.stop()
    rig.advance(0.5)
    daq.start()
    assert daq.read_block().start_index == 0
    with pytest.raises(InterlockError, match="already acquiring"):
        daq.start()


def test_overflow_hook_and_outside_advances_lose_data_and_stop():
    rig = world()
    daq = SimulatedDAQ(rig)
    with pytest.raises(InterlockError, match="not acquiring"):
        daq.read_block()
    daq.start()
    daq.read_block()
    daq.inject_overflow()
    with pytest.raises(DataLossError, match="overflow"):
        daq.read_block()
    assert not daq.acquiring
    daq.start()
    rig.advance(0.01)
    with pytest.raises(DataLossError, match="10 samples were taken"):
        daq.read_block()


def test_daq_channels_must_be_the_worlds():
    with pytest.raises(InputError, match="must be the world's channels"):
        SimulatedDAQ(world(), channels=(Channel("a", "m"),))
    with pytest.raises(InputError, match="samples per block 0"):
        SimulatedDAQ(world(), samples_per_block=0)


def test_simulated_shaker_sets_the_worlds_shaker_and_refuses_with_limit_errors():
    rig = world()
    shaker = SimulatedShaker(rig)
    rig.advance(0.5)
    shaker.sine(3.0, 1.5)
    state = shaker.state()
    assert (state.mode, state.level, state.frequency, state.since) == (
        ShakerMode.SINE,
        1.5,
        3.0,
        0.5,
    )
    with pytest.raises(LimitError, match=r"shaker level 50.0 V exceeds"):
        shaker.white_noise(50.0)
    assert shaker.state().mode is ShakerMode.SINE
    shaker.safe_state()
    assert shaker.state().mode is ShakerMode.OFF


def test_the_shaker_makes_the_node_probe_see_the_drive_through_the_rate():
    quiet = (
        ProbeSettings("antinode", 0.0, noise=0.0),
        ProbeSettings("node", math.pi / 4, noise=0.0),
    )
    still, shaken = (World(RigSettings(probes=quiet)) for _ in range(2))
    for rig in (still, shaken):
        rig.generator.sine(10.4, 1.0)
    SimulatedShaker(shaken).white_noise(2.0)
    node_still = still.advance(20.0).volts[-5000:, 1]
    node_shaken = shaken.advance(20.0).volts[-5000:, 1]
    assert np.std(node_shaken) > 10.0 * np.std(node_still)
