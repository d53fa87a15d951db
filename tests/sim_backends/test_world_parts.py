"""Table, generator, seeds and settings of the simulated rig."""

import math

import numpy as np
import pytest

from labgyro.errors import InputError
from sim_backends.config import (
    GeneratorSettings,
    ProbeSettings,
    RigSettings,
    RingSettings,
    ShakerSettings,
    TableSettings,
)
from sim_backends.world import RealTimeClock, SweepKind, World

ACCELERATION = 2.0

pytestmark = pytest.mark.usefixtures("world_steps")


def table_world():
    world = World(RigSettings(table=TableSettings(acceleration=ACCELERATION, profile_velocity=1.5)))
    world.table.servo_on()
    return world


def motion_over(world, duration, samples=20001):
    times = world.time + np.linspace(0.0, duration, samples)
    return times, *world.table.motion(times)


def test_jog_ramps_at_the_acceleration_limit_and_position_integrates_the_rate():
    world = table_world()
    world.table.jog(3.0)
    times, position, rate, _ = motion_over(world, 4.0)
    np.testing.assert_allclose(rate, np.minimum(ACCELERATION * times, 3.0), atol=1e-12)
    integral = np.concatenate([[0.0], np.cumsum(np.diff(times) * 0.5 * (rate[1:] + rate[:-1]))])
    np.testing.assert_allclose(position, integral, atol=1e-9)


@pytest.mark.parametrize("angle", [5.0, -0.4, 0.0])
def test_a_move_is_a_trapezoid_within_the_limits_that_reaches_its_target(angle):
    world = table_world()
    world.table.move_relative(angle)
    times, position, rate, _ = motion_over(world, 8.0)
    assert position[-1] == pytest.approx(angle, abs=1e-12)
    assert rate[-1] == 0.0
    assert np.max(np.abs(rate)) <= 1.5 + 1e-12
    assert np.max(np.abs(np.diff(rate) / np.diff(times))) <= ACCELERATION * (1 + 1e-9)
    if angle:
        assert np.all(np.sign(rate[rate != 0]) == np.sign(angle))
    world.advance(8.0)
    assert not world.table.status().moving


def test_a_move_while_jogging_stops_first_then_reaches_the_absolute_target():
    world = table_world()
    world.table.jog(-1.0)
    world.advance(2.0)
    world.table.move_absolute(2.0)
    times, position, rate, _ = motion_over(world, 10.0)
    assert position[-1] == pytest.approx(2.0, abs=1e-12)
    assert np.max(np.abs(np.diff(rate) / np.diff(times))) <= ACCELERATION * (1 + 1e-9)
    integral = position[0] + np.concatenate(
        [[0.0], np.cumsum(np.diff(times) * 0.5 * (rate[1:] + rate[:-1]))]
    )
    np.testing.assert_allclose(position, integral, atol=1e-9)


def test_stop_decelerates_and_the_world_samples_follow_the_table():
    world = table_world()
    world.table.jog(2.0)
    world.advance(1.5)
    world.table.stop()
    world.advance(0.5)
    status = world.table.status()
    assert status.rate == pytest.approx(1.0, abs=1e-12)
    world.advance(0.6)
    status = world.table.status()
    assert (status.rate, status.moving) == (0.0, False)
    assert status.position == pytest.approx(1.0 + 2.0 * 0.5 + 1.0, abs=1e-12)


def test_table_refuses_motion_with_the_servo_off_and_beyond_the_maximum_rate():
    world = World()
    with pytest.raises(InputError, match="servo is off"):
        world.table.jog(1.0)
    world.table.servo_on()
    with pytest.raises(InputError, match=r"jog rate 100.0 rad/s exceeds the maximum rate 8.72"):
        world.table.jog(100.0)
    world.table.jog(1.0)
    world.table.servo_off()
    assert world.table.status().servo_on is False
    world.advance(1.0)
    assert world.table.status().rate == 0.0


def phase_rate(generator, times):
    """2 pi f from the output: the derivative of the unwrapped phase of the sine."""
    phase = generator.phase(times)
    return np.gradient(phase, times) / (2 * math.pi)


@pytest.mark.parametrize("kind", [SweepKind.LINEAR, SweepKind.LOG])
def test_a_continuous_sweep_has_the_frequency_law_and_a_continuous_phase(kind):
    world = World()
    generator = world.generator
    generator.set_amplitude(2.0)
    generator.set_sweep(kind, 5.0, 15.0, 0.25, continuous=True)
    times = np.linspace(0.0, 9.0, 900001)
    law = generator.instantaneous_frequency(times)
    expected = (
        5.0 + 10.0 * (times % 4.0) / 4.0
        if kind is SweepKind.LINEAR
        else 5.0 * 3.0 ** ((times % 4.0) / 4.0)
    )
    np.testing.assert_allclose(law, expected, rtol=1e-12)
    inside = np.abs((times + 0.01) % 4.0 - 0.01) > 0.01  # away from the restarts
    inside[-1] = False  # and from the one-sided end of the gradient
    np.testing.assert_allclose(phase_rate(generator, times)[inside], expected[inside], rtol=1e-6)
    steps = np.abs(np.diff(generator.output(times)))
    assert np.max(steps) < 2.0 * math.pi * 15.0 * (times[1] - times[0])


def test_a_single_sweep_waits_for_its_trigger_and_the_phase_survives_changes():
    world = World()
    generator = world.generator
    generator.sine(10.0, 1.0)
    world.advance(0.012)
    before = generator.output(np.array([world.time]))
    generator.set_frequency(11.0)
    assert generator.output(np.array([world.time])) == pytest.approx(before, abs=1e-12)
    generator.set_sweep(SweepKind.LINEAR, 8.0, 12.0, 1.0, continuous=False)
    assert generator.sweep_done
    assert generator.instantaneous_frequency(np.array([world.time + 0.5])) == pytest.approx(8.0)
    generator.trigger()
    assert not generator.sweep_done
    world.advance(0.5)
    assert generator.instantaneous_frequency(np.array([world.time])) == pytest.approx(10.0)
    world.advance(0.6)
    assert generator.sweep_done
    generator.safe_state()
    assert (generator.amplitude, generator.offset, generator.sweep) == (0.01, 0.0, None)


def test_generator_and_shaker_refuse_values_outside_their_limits():
    world = World()
    with pytest.raises(InputError, match=r"amplitude 20.0 Vpp is outside 0.01 to 10.0 Vpp"):
        world.generator.set_amplitude(20.0)
    with pytest.raises(InputError, match=r"generator frequency -1.0 Hz must be > 0"):
        world.generator.set_frequency(-1.0)
    with pytest.raises(InputError, match="no single sweep"):
        world.generator.trigger()
    with pytest.raises(InputError, match=r"shaker level 11.0 V exceeds 10.0 V"):
        world.shaker.white_noise(11.0)


def noisy_world(seed):
    world = World(RigSettings(seed=seed))
    world.generator.sine(10.4, 1.0)
    world.table.servo_on()
    world.table.jog(1.0)
    world.shaker.white_noise(1.0)
    return world


def test_same_seed_same_samples_whatever_the_chunks_and_another_seed_other_noise():
    whole = noisy_world(7).advance(3.0).volts
    world = noisy_world(7)
    pieces = np.vstack([world.advance(d).volts for d in (0.5, 0.001, 2.499)])
    np.testing.assert_allclose(pieces, whole, rtol=1e-9, atol=1e-12)
    other = noisy_world(8).advance(3.0).volts
    assert np.all(other[:, :2] != whole[:, :2])
    np.testing.assert_array_equal(other[:, 2], whole[:, 2])  # the generator has no noise


def test_advance_returns_consecutive_samples_at_the_sample_rate():
    world = World()
    first, second = world.advance(0.25), world.run_until(0.5)
    assert (first.start_index, len(first.volts)) == (0, 250)
    assert (second.start_index, len(second.volts)) == (250, 250)
    assert first.channels == ("antinode", "node", "excitation")
    assert world.time == pytest.approx(0.5)
    with pytest.raises(InputError, match="before the world time"):
        world.run_until(0.1)


def test_the_real_time_clock_sleeps_until_wall_time_catches_up():
    wall, sleeps = [100.0], []

    def sleep(seconds):
        sleeps.append(seconds)
        wall[0] += seconds

    clock = RealTimeClock(2.0, monotonic=lambda: wall[0], sleep=sleep)
    world = World(clock=clock)
    world.advance(1.0)
    wall[0] += 0.1
    world.advance(1.0)
    assert sleeps == pytest.approx([0.5, 0.4])


@pytest.mark.parametrize(
    ("make", "message"),
    [
        (lambda: RigSettings(substeps=0), "substeps 0 must be an integer >= 1"),
        (lambda: RigSettings(seed=-1), "seed -1 must be"),
        (lambda: RigSettings(sample_rate=0.0), "sample rate 0.0 Hz must be > 0"),
        (lambda: RingSettings(damping_ratio=-0.1), "damping ratio -0.1 must be >= 0"),
        (lambda: ProbeSettings("p", 0.0, sensitivity=0.0), "sensitivity 0.0 V/m must not be zero"),
        (lambda: ProbeSettings("p", 0.0, spot_half_angle=2.0), "must be < pi/2"),
        (lambda: TableSettings(max_rate=1.0, profile_velocity=2.0), "exceeds the maximum rate"),
        (lambda: GeneratorSettings(min_amplitude=1.0, max_amplitude=0.5), "is below the minimum"),
        (lambda: ShakerSettings(beam_frequency_hz=0.0), "beam frequency 0.0 Hz must be > 0"),
        (lambda: RigSettings(probes=(ProbeSettings("a", 0.0), ProbeSettings("a", 1.0))), "unique"),
        (lambda: World(RigSettings(ring=RingSettings(frequency_hz=5.0))), "below the 7.52"),
        (lambda: World().advance(-1.0), "advance duration -1.0 s must be >= 0"),
        (lambda: RealTimeClock(0.0), "clock speed factor 0.0 must be > 0"),
        (lambda: ProbeSettings("p", 0.0, nonlinearity=math.inf), "nonlinearity inf 1/m"),
    ],
)
def test_bad_settings_are_refused_with_the_value_and_the_limit(make, message):
    with pytest.raises(InputError, match=message):
        make()


def test_a_nonlinear_probe_reads_sensitivity_times_d_plus_c_d_squared():
    """Two noiseless probes at one angle, one linear: the other's volts follow from its d."""
    c = 2e3  # 1/m: 2 % at 10 um
    probes = (
        ProbeSettings("linear", 0.0, noise=0.0, offset=0.1),
        ProbeSettings("quadratic", 0.0, noise=0.0, offset=0.1, nonlinearity=c),
    )
    world = World(RigSettings(probes=probes))
    world.generator.sine(10.4, 2.0)
    volts = world.advance(3.0).volts
    deflection = (volts[:, 0] - 0.1) / probes[0].sensitivity
    assert np.max(np.abs(deflection)) > 1e-6  # the ring is moving
    expected = probes[1].sensitivity * (deflection + c * deflection**2) + 0.1
    np.testing.assert_allclose(volts[:, 1], expected, rtol=1e-12, atol=1e-12)
