"""The sampled loop model against a brute-force simulation and closed-form answers."""

import math

import numpy as np
import pytest

from labgyro.analysis.loop_model import (
    LoopTiming,
    closed_loop,
    margins,
    plant_steps,
    settling_updates,
    spectral_radius,
    step_response,
)
from labgyro.errors import InputError

#: The rig's loop: 1 s updates, 8 cycles of 10.4 Hz, 0.1 s delay, tau at zeta 0.005.
RIG = LoopTiming(1.0, 8 / 10.4, 0.1, 1.0 / (2 * math.pi * 0.005 * 10.4))


def brute_force(timing, kp, ki, updates, rho=1.0, steps_per_interval=20_000):
    """The loop simulated on a fine time grid: the lag integrated exactly per tiny step,
    the window averaged by the trapezoid rule, the command held and delayed.

    Written from the description of the loop, not from loop_model's algebra: the step
    of the natural frequency makes u = 1 until the first command changes it.
    """
    dt = timing.interval_s / steps_per_interval
    decay = math.exp(-dt / timing.time_constant_s)
    window = round(timing.window_s / dt)
    delay = round(timing.delay_s / dt)
    x, active, pending, command = 0.0, 1.0, None, 0.0
    previous_y, errors = 0.0, []
    history = []
    for _ in range(updates):
        history = [x]
        for step in range(steps_per_interval):
            if pending is not None and step == delay:
                active, pending = pending, None
            x = active + (x - active) * decay
            history.append(x)
        values = np.array(history[-window - 1 :])
        y = float(np.trapezoid(values, dx=dt) / (window * dt))
        errors.append(y)
        command += kp * (y - previous_y) + ki * y
        previous_y = y
        pending = 1.0 - rho * command
        if delay == 0:
            active, pending = pending, None
    return np.array(errors)


@pytest.mark.parametrize(
    ("timing", "kp", "ki", "rho"),
    [
        (RIG, 0.5, 0.4, 1.0),
        (LoopTiming(1.0, 0.5, 0.3, 0.19), 0.0, 0.75, 1.0),  # the window sees the old command
        (LoopTiming(0.5, 0.5, 0.0, 7.7), 0.9, 0.65, 2.0),
    ],
)
def test_the_step_response_equals_a_brute_force_simulation(timing, kp, ki, rho):
    model = step_response(timing, kp, ki, 25, rho)
    simulated = brute_force(timing, kp, ki, 25, rho)
    np.testing.assert_allclose(model, simulated, atol=1e-5)  # the grid rounds W to dt


def test_a_static_plant_under_pure_integral_control_has_the_textbook_margins():
    """tau << T, W = T, no delay: y_k = u_(k-1), L(z) = Ki / (z - 1). Stable for 0 < Ki < 2,
    so the gain margin is 2 / Ki; |L| = 1 at 2 sin(w / 2) = Ki, phase margin 90 - asin(Ki/2)."""
    timing = LoopTiming(1.0, 1.0, 0.0, 1e-7)
    found = margins(timing, 0.0, 0.5)
    assert found.gain_margin == pytest.approx(4.0, rel=1e-3)
    assert found.phase_margin_deg == pytest.approx(90.0 - math.degrees(math.asin(0.25)), abs=0.01)
    crossover = 2.0 * math.asin(0.25) / (2.0 * math.pi)
    assert found.crossover_hz == pytest.approx(crossover, rel=1e-3)
    assert found.spectral_radius == pytest.approx(0.5, abs=1e-6)  # the pole at 1 - Ki


@pytest.mark.parametrize(("kp", "ki"), [(0.5, 0.4), (0.9, 0.65), (0.0, 0.3)])
def test_the_gain_margin_is_where_the_closed_loop_poles_leave_the_unit_circle(kp, ki):
    found = margins(RIG, kp, ki)
    assert spectral_radius(RIG, kp, ki, 0.98 * found.gain_margin) < 1.0
    assert spectral_radius(RIG, kp, ki, 1.02 * found.gain_margin) > 1.0


def test_the_defaults_have_their_documented_margins_at_q_100():
    """manuals/theory.md's numbers for the defaults (Kp 0.5, Ki 0.4) at zeta 0.005."""
    found = margins(RIG, 0.5, 0.4)
    assert found.gain_margin == pytest.approx(8.31, abs=0.01)
    assert found.phase_margin_deg == pytest.approx(57.0, abs=0.1)
    assert settling_updates(step_response(RIG, 0.5, 0.4, 100), 0.05) == 10


def test_plant_steps_hold_the_steady_state():
    """A constant command u keeps x = u: a + b_old + b_new = 1 and c + d_old + d_new = 1."""
    steps = plant_steps(RIG)
    assert steps.a + steps.b_old + steps.b_new == pytest.approx(1.0, abs=1e-12)
    assert steps.c + steps.d_old + steps.d_new == pytest.approx(1.0, abs=1e-12)
    assert closed_loop(RIG, 0.5, 0.4).shape == (4, 4)


def test_settling_counts_from_the_last_excursion():
    assert settling_updates([1.0, 0.5, 0.01, 0.2, 0.01, 0.0], 0.05) == 5
    assert settling_updates([0.01, 0.0], 0.05) == 1


@pytest.mark.parametrize(
    ("arguments", "match"),
    [
        ((1.0, 1.5, 0.1, 3.0), "window 1.5 s must not be longer than the update interval"),
        ((1.0, 0.5, 1.0, 3.0), "command delay 1 s must be shorter"),
        ((0.0, 0.5, 0.1, 3.0), "update interval 0.0 s must be > 0"),
        ((1.0, 0.5, 0.1, -1.0), "plant time constant -1.0 s must be > 0"),
    ],
)
def test_bad_timings_are_refused(arguments, match):
    with pytest.raises(InputError, match=match):
        LoopTiming(*arguments)


def test_the_model_predicts_the_simulated_rings_loop_after_a_step():
    """The world's ring (zeta 0.005) driven at its natural frequency until steady; the drive
    then steps 0.2 half-bandwidths below the mode and the phase loop (the protocol's
    measurement and PI, commands acting at once on virtual time) pulls it back. The
    detuning it measures, in units of the step, follows the model's step response to
    within 0.015 (the probe noise gives about 0.0025 a window)."""
    from labgyro.analysis.phase_lock import (
        Gains,
        detuning,
        phase_error,
        pi_step,
        travelling_wave,
        window_response,
    )
    from labgyro.rig import world_settings
    from labgyro.rig_config import load_rig_config
    from sim_backends.world import World

    world = World(world_settings(load_rig_config()))
    zeta, rate_hz = world.settings.ring.damping_ratio, world.settings.sample_rate
    f0 = world.truth(0.0).natural_frequencies_hz[0]
    world.generator.sine(f0, 0.1)
    world.advance(40.0)
    step, gains = 0.2, Gains(0.5, 0.4)
    frequency = f0 - step * zeta * f0
    world.generator.set_frequency(frequency)
    calibration = np.array([1e4, 1e4, 1.0])  # the probes' 10 V/mm, the excitation in V
    window = round(8 * rate_hz / f0)
    previous, measured = 0.0, []
    for _ in range(25):
        samples = world.advance(1.0).volts[-window:] / calibration
        response = window_response(samples[:, :2], samples[:, 2], rate_hz)
        x = detuning(phase_error(travelling_wave(*response.responses, 1), -math.pi / 2))
        measured.append(x / step)
        frequency += zeta * frequency * pi_step(x, previous, gains)
        previous = x
        world.generator.set_frequency(frequency)
    timing = LoopTiming(1.0, window / rate_hz, 0.0, 1.0 / (2 * math.pi * zeta * f0))
    model = step_response(timing, 0.5, 0.4, 25)
    assert np.max(np.abs(np.array(measured) - model)) < 0.015
    assert max(measured) > 0.4  # a real transient, not a flat line
