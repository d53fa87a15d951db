"""The simulated rig's ring against the model's own predictions (receptance, drive resonance)."""

import math

import numpy as np
import pytest

from labgyro.ring import drive_resonance
from sim_backends.world import World

HZ = 1.0 / (2.0 * math.pi)

pytestmark = pytest.mark.usefixtures("world_steps")


def drive_volts_per_modal_force(world):
    """Probe volts per unit receptance: 1 Vpp gives 0.5 sin(w t) V = Re(-0.5j exp(j w t))."""
    return -0.5j * world.excitation.modal_force_per_volt[0] * world.settings.probes[0].sensitivity


def test_a_sine_at_the_stationary_resonance_moves_the_anti_node_not_the_node(steady_amplitudes):
    world = World()  # default probes: noise and a finite spot
    frequency = world.truth().drive_resonance_hz
    world.generator.sine(frequency, 1.0)
    antinode, node = np.abs(steady_amplitudes(world, frequency, 30.0, 10.0))
    assert antinode > 100.0 * node
    assert antinode > 100.0 * world.settings.probes[1].noise


def spin_amplitudes(quiet_settings, steady_amplitudes, rate, frequency):
    world = World(quiet_settings(damping_ratio=0.02))
    world.table.servo_on()
    world.table.jog(rate)
    world.generator.sine(frequency, 1.0)
    return world, steady_amplitudes(world, frequency, 12.0, 4.0)


def test_rotation_transfers_vibration_to_the_node_as_the_receptance_predicts(
    quiet_settings, steady_amplitudes
):
    frequency = 10.4
    ratios = []
    for rate in (0.5, 1.0, 2.0):
        world, (antinode, node) = spin_amplitudes(
            quiet_settings, steady_amplitudes, rate, frequency
        )
        receptance = world.ring.system(rate).receptance(2 * math.pi * frequency)
        scale = drive_volts_per_modal_force(world)
        assert antinode == pytest.approx(scale * receptance[0, 0], rel=1e-3)
        assert node == pytest.approx(scale * receptance[1, 0], rel=1e-3)
        ratios.append(abs(node / antinode))
    assert ratios[0] < ratios[1] < ratios[2]
    assert ratios[1] == pytest.approx(2 * ratios[0], rel=0.1)  # linear in the rate at low rate


def scanned_resonance(quiet_settings, steady_amplitudes, ring, rate, frequencies):
    amplitudes, expected = [], []
    for frequency in frequencies:
        world = World(quiet_settings(damping_ratio=0.02, **ring))
        if rate:
            world.table.servo_on()
            world.table.jog(rate)
        world.generator.sine(frequency, 1.0)
        amplitudes.append(abs(steady_amplitudes(world, frequency, 10.0, 3.0)[0]))
        expected.append(abs(world.ring.system(rate).receptance(2 * math.pi * frequency)[0, 0]))
    amplitudes = np.array(amplitudes)
    best = int(np.argmax(amplitudes))
    assert 0 < best < len(frequencies) - 1, "the scan must bracket the peak"
    left, middle, right = np.log(amplitudes[best - 1 : best + 2])
    step = frequencies[1] - frequencies[0]
    peak = frequencies[best] + 0.5 * step * (left - right) / (left - 2 * middle + right)
    shape = amplitudes / amplitudes.max()
    np.testing.assert_allclose(shape, np.array(expected) / max(expected), rtol=2e-3)
    return peak, drive_resonance(world.ring.system(rate)) * HZ


@pytest.mark.parametrize(
    ("ring", "rate", "centre"),
    [
        ({"point_mass_fraction": 0.05, "point_mass_angle": 0.0}, 0.0, 10.0),
        ({"point_mass_fraction": 0.05, "point_mass_angle": math.pi / 4}, 0.0, 10.3),
        ({}, 3.0, 10.0),
    ],
)
def test_scanned_resonance_is_the_models_drive_resonance(
    quiet_settings, steady_amplitudes, ring, rate, centre
):
    frequencies = centre + 0.04 * np.arange(-5, 6)
    peak, predicted = scanned_resonance(quiet_settings, steady_amplitudes, ring, rate, frequencies)
    assert peak == pytest.approx(predicted, abs=0.01)


def test_a_mass_at_the_anti_node_lowers_the_scanned_resonance_more_than_at_a_node(
    quiet_settings, steady_amplitudes
):
    frequencies = 10.15 + 0.05 * np.arange(-8, 9)
    peaks = [
        scanned_resonance(
            quiet_settings,
            steady_amplitudes,
            {"point_mass_fraction": 0.05, "point_mass_angle": angle},
            0.0,
            frequencies,
        )[0]
        for angle in (0.0, math.pi / 4)
    ]
    assert peaks[0] < peaks[1] - 0.2
    assert peaks[1] < 10.4


def test_the_uniform_ring_at_rest_has_the_calibrated_frequency_twice():
    truth = World().truth()
    assert truth.natural_frequencies_hz == pytest.approx((10.4, 10.4), rel=1e-9)
    spinning = World().truth(2.0).natural_frequencies_hz
    assert spinning.omega1 < 10.4 < spinning.omega2


def test_the_shaker_drives_the_rate_through_the_beam_transfer_function():
    world = World()
    shaker = world.settings.shaker
    frequency, level = 3.0, 2.0
    world.shaker.sine(frequency, level)
    samples = 20000
    rate, derivative = world.shaker.fluctuation(0.0, samples)
    step = world.settings.step
    times = step * (np.arange(rate.size) + 0.5)
    tail = times > 5.0
    measured = 2.0 * np.mean(rate[tail] * np.exp(-2j * math.pi * frequency * times[tail]))
    wb, s = 2 * math.pi * shaker.beam_frequency_hz, 2j * math.pi * frequency
    beam = shaker.coupling_gain * wb**2 / (s**2 + 2 * shaker.beam_damping_ratio * wb * s + wb**2)
    # The drive is held over each step: a delay of half a step on top of the beam.
    expected = level * beam * np.exp(-0.5 * s * step) / 1j
    assert measured == pytest.approx(expected, rel=1e-4)
    np.testing.assert_allclose(
        derivative[tail][:-1],
        np.gradient(rate, step)[tail][:-1],
        rtol=0,
        atol=1e-4 * abs(measured) * wb,
    )


def test_spot_average_is_the_mode_shape_averaged_over_the_spot():
    from sim_backends.config import ProbeSettings, RigSettings

    spot = 0.2
    probes = (
        ProbeSettings("a", 0.3, noise=0.0, spot_half_angle=spot),
        ProbeSettings("b", 0.3, noise=0.0, spot_half_angle=0.0),
    )
    world = World(RigSettings(probes=probes))
    angles = np.linspace(0.3 - spot, 0.3 + spot, 20001)
    q = np.array([[1e-4, -2e-4]])
    shape = q[0, 0] * np.cos(2 * angles) + q[0, 1] * np.sin(2 * angles)
    volts = world.probes.volts(q)[0]
    assert volts[0] == pytest.approx(1e4 * np.trapezoid(shape, angles) / (2 * spot), rel=1e-8)
    assert volts[1] == pytest.approx(
        1e4 * (q[0, 0] * math.cos(0.6) + q[0, 1] * math.sin(0.6)), rel=1e-12
    )


def test_a_shaker_switched_off_rings_down_to_an_exactly_steady_rate():
    world = World()
    world.shaker.white_noise(1.0)
    world.advance(1.0)
    world.shaker.off()
    rate, _ = world.shaker.fluctuation(world.time, 100)
    assert np.max(np.abs(rate)) > 0.0  # the beam still rings
    world.advance(10.0)
    rate, derivative = world.shaker.fluctuation(world.time, 100)
    assert not np.any(rate) and not np.any(derivative)
