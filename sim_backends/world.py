"""The simulated rig: table, generator, shaker, ring and probes, coupled on one clock.

Time is the world's virtual time, s from its creation, quantised to the ring's step
h = 1 / (sample_rate substeps). Commands act at the current time; :meth:`World.advance`
moves time on and returns the probe samples at the DAQ rate. Sample k is taken at
t = k / sample_rate, so consecutive calls return a gap-free record. The physics of the
ring is :class:`labgyro.stochastic.forced.ForcedRing`, built from :mod:`labgyro.ring`.
All values SI: rad, rad/s, rad/s^2, Hz, s, V, m, N.
"""

import bisect
import enum
import math
import time as wall
from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np
from scipy.linalg import expm

from drivers.interfaces import ShakerMode, ShakerState, TableStatus
from labgyro.errors import InputError
from labgyro.ring import (
    ModalSystem,
    NaturalFrequencies,
    calibrate_radial_support,
    drive_resonance,
    modal_force,
    modal_system,
    natural_frequencies,
    point_mass_matrix,
    preset,
    ring_constants,
)
from labgyro.stochastic import forced
from labgyro.stochastic.forced import ForcedRing, held_input_midpoints
from labgyro.validation import require_finite, require_non_negative, require_positive
from sim_backends.config import (
    GeneratorSettings,
    ProbeSettings,
    RigSettings,
    ShakerSettings,
    TableSettings,
)

#: Beam rate (rad/s) and rate derivative (rad/s^2) below which a ringing-down beam is at rest.
BEAM_AT_REST = 1e-15
#: Output samples integrated per chunk (bounds memory; the result does not depend on it).
CHUNK_SAMPLES = 4096
#: Normal draws a noise stream takes from its generator at once (the draws do not depend on it).
DRAWS_AHEAD = 4096


class NormalStream:
    """Unit normal draws of one or more generators, each in its own order, drawn ahead.

    numpy's Generator fills its output in order, so n draws and then m are the n + m of
    one call: drawing ahead changes no number, and saves a call per block.
    """

    def __init__(self, rngs: list[np.random.Generator]) -> None:
        self._rngs = rngs
        self._ahead = np.empty((len(rngs), 0))
        self._used = 0

    def take(self, count: int) -> np.ndarray:
        """The next ``count`` draws of each generator, (generators, count)."""
        if self._used + count > self._ahead.shape[1]:
            kept = self._ahead[:, self._used :]
            fresh = np.empty((len(self._rngs), max(DRAWS_AHEAD, count - kept.shape[1])))
            for rng, row in zip(self._rngs, fresh, strict=True):
                rng.standard_normal(out=row)
            self._ahead, self._used = np.hstack([kept, fresh]), 0
        taken = self._ahead[:, self._used : self._used + count]
        self._used += count
        return taken


# ---------------------------------------------------------------------------------------
# Clocks


class FastClock:
    """Virtual time runs as fast as the computer allows."""

    def pace(self, world_time: float) -> None:
        """Return at once."""


class RealTimeClock:
    """Virtual time follows wall time times ``speed``: ``pace`` sleeps until it has caught up.

    The first call anchors virtual time to wall time; the world paces before and after
    each advance. ``monotonic`` and ``sleep`` default to the time module's and may be
    injected.
    """

    def __init__(
        self,
        speed: float = 1.0,
        *,
        monotonic: Callable[[], float] = wall.monotonic,
        sleep: Callable[[float], None] = wall.sleep,
    ) -> None:
        self.speed = require_positive("clock speed factor", speed)
        self._monotonic, self._sleep = monotonic, sleep
        self._start: float | None = None

    def anchor(self, world_time: float) -> None:
        """Let ``world_time`` (s) be now: the world stood still until now (a DAQ starts)."""
        self._start = self._monotonic() - world_time / self.speed

    def delay(self, seconds: float) -> None:
        """Hold world time back by ``seconds`` of wall time (a simulation slower than its pace)."""
        if self._start is not None:
            self._start += seconds

    def world_time_now(self) -> float:
        """The world time that wall time has reached, s (anchors at 0 on first use)."""
        if self._start is None:
            self.anchor(0.0)
        return (self._monotonic() - self._start) * self.speed

    def pace(self, world_time: float) -> None:
        """Sleep until ``world_time`` (s of virtual time) / speed of wall time has passed."""
        if self._start is None:
            self.anchor(world_time)
        lag = self._start + world_time / self.speed - self._monotonic()
        if lag > 0.0:
            self._sleep(lag)


Clock = FastClock | RealTimeClock

# ---------------------------------------------------------------------------------------
# Table


@dataclass(frozen=True)
class _Segment:
    """Constant acceleration from ``start`` (s): rate and position at ``start``."""

    start: float
    position: float
    rate: float
    acceleration: float


class Table:
    """The rate table's servo and motion: acceleration-limited jogs, trapezoidal moves, stop.

    Motion is a plan of constant-acceleration segments, so position is the exact
    integral of the rate. Positions are unwrapped (rad, may exceed 2 pi).
    """

    def __init__(self, settings: TableSettings, now: Callable[[], float]) -> None:
        self.max_rate = settings.max_rate
        self.acceleration = settings.acceleration
        self.profile_velocity = settings.profile_velocity
        self.standstill_rate = settings.standstill_rate
        self.servo = False
        self._now = now
        self._plan = [_Segment(0.0, 0.0, 0.0, 0.0)]
        self._fields, self._fields_of = np.zeros((0, 4)), None

    def servo_on(self) -> None:
        """Switch the servo on (the table holds its position)."""
        self.servo = True

    def servo_off(self) -> None:
        """Stop (decelerating) and switch the servo off."""
        self.stop()
        self.servo = False

    def set_max_rate(self, rate: float) -> None:
        """Largest allowed |rate|, rad/s."""
        self.max_rate = require_positive("table maximum rate", rate, "rad/s")

    def set_acceleration(self, acceleration: float) -> None:
        """Acceleration of jogs, moves and stops, rad/s^2."""
        self.acceleration = require_positive("table acceleration", acceleration, "rad/s^2")

    def set_profile_velocity(self, rate: float) -> None:
        """Cruise rate of position moves, rad/s, at most the maximum rate."""
        self.profile_velocity = self._within_max("profile velocity", rate)

    def jog(self, rate: float) -> None:
        """Accelerate (at the acceleration limit) to ``rate`` rad/s and hold it."""
        self._require_servo("jog")
        self._replan(self._ramp_to(self._within_max("jog rate", rate, signed=True)))

    def move_relative(self, angle: float) -> None:
        """Move by ``angle`` rad from the position at the end of the current motion's stop."""
        self._require_servo("relative move")
        require_finite("relative move", angle, "rad")
        self._move(lambda stopped_at: stopped_at + angle)

    def move_absolute(self, angle: float) -> None:
        """Move to position ``angle`` rad (stopping first if moving)."""
        self._require_servo("absolute move")
        require_finite("absolute move target", angle, "rad")
        self._move(lambda stopped_at: angle)

    def stop(self) -> None:
        """Decelerate at the acceleration limit to rest (allowed with the servo off)."""
        self._replan(self._ramp_to(0.0))

    def displace(self, angle: float) -> None:
        """Turn the table by ``angle`` rad from outside the servo (by hand), at once."""
        require_finite("displacement by hand", angle, "rad")
        now = self._now()
        position, rate, acceleration = (float(v) for v in self.motion(np.array(now)))
        later = [replace(s, position=s.position + angle) for s in self._plan if s.start > now]
        self._replan([_Segment(now, position + angle, rate, acceleration), *later])

    def motion(self, times: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Position (rad), rate (rad/s) and acceleration (rad/s^2) at ``times`` (s, sorted)."""
        times = np.asarray(times, dtype=float)
        fields, elapsed = self._segments_at(times)
        position = fields[..., 1] + (fields[..., 2] + 0.5 * fields[..., 3] * elapsed) * elapsed
        return (position, *self._rate(times, fields, elapsed))

    def rate(self, times: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Rate (rad/s) and acceleration (rad/s^2) at ``times`` (s, sorted; an array)."""
        fields, elapsed = self._segments_at(times)
        return self._rate(times, fields, elapsed)

    def _segments_at(self, times: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Each time's segment (start, position, rate, acceleration) and the time into it."""
        plan = self._plan_fields()
        if times.size and times.flat[0] >= plan[-1, 0]:  # all in the last segment
            fields = plan[-1]
        else:
            fields = plan[np.maximum(np.searchsorted(plan[:, 0], times, side="right") - 1, 0)]
        return fields, times - fields[..., 0]

    @staticmethod
    def _rate(
        times: np.ndarray, fields: np.ndarray, elapsed: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        rate = fields[..., 2] + fields[..., 3] * elapsed
        acceleration = fields[..., 3] if fields.ndim == 2 else np.full(times.shape, fields[3])
        return rate, acceleration

    def status(self) -> TableStatus:
        """Servo, motion, position and rate now."""
        now = self._now()
        position, rate, acceleration = (float(v) for v in self.motion(np.array(now)))
        moving = abs(rate) > self.standstill_rate or acceleration != 0.0
        return TableStatus(servo_on=self.servo, moving=moving, position=position, rate=rate)

    def prune(self) -> None:
        """Forget segments that ended before now."""
        current = bisect.bisect_right([s.start for s in self._plan], self._now()) - 1
        if current > 0:
            self._plan = self._plan[current:]

    def _state_now(self) -> tuple[float, float, float]:
        now = self._now()
        position, rate, _ = self.motion(np.array(now))
        return now, float(position), float(rate)

    def _ramp_to(self, target: float) -> list[_Segment]:
        """Segments from now to ``target`` rad/s at the acceleration limit, then holding it."""
        now, position, rate = self._state_now()
        duration = abs(target - rate) / self.acceleration
        if duration == 0.0:
            return [_Segment(now, position, rate, 0.0)]
        push = math.copysign(self.acceleration, target - rate)
        reached = position + (rate + 0.5 * push * duration) * duration
        return [_Segment(now, position, rate, push), _Segment(now + duration, reached, target, 0.0)]

    def _move(self, target_of: Callable[[float], float]) -> None:
        stopping = self._ramp_to(0.0)
        rest = stopping[-1]
        target = target_of(rest.position)
        distance = target - rest.position
        sign, accel = math.copysign(1.0, distance), self.acceleration
        cruise_rate = min(self.profile_velocity, math.sqrt(abs(distance) * accel))
        ramp = cruise_rate / accel
        cruise = max(abs(distance) / cruise_rate - ramp, 0.0) if cruise_rate > 0.0 else 0.0
        t, x, v = rest.start, rest.position, sign * cruise_rate
        plan = stopping[:-1]
        if cruise_rate > 0.0:
            plan += [
                _Segment(t, x, 0.0, sign * accel),
                _Segment(t + ramp, x + 0.5 * v * ramp, v, 0.0),
                _Segment(t + ramp + cruise, x + v * (0.5 * ramp + cruise), v, -sign * accel),
            ]
        plan.append(_Segment(t + 2.0 * ramp + cruise, target, 0.0, 0.0))
        self._replan(plan)

    def _plan_fields(self) -> np.ndarray:
        """The plan as an array (segments, 4) of start, position, rate, acceleration."""
        if self._fields_of is not self._plan:
            segments = [(s.start, s.position, s.rate, s.acceleration) for s in self._plan]
            self._fields, self._fields_of = np.array(segments), self._plan
        return self._fields

    def _replan(self, segments: list[_Segment]) -> None:
        now = segments[0].start
        keep = bisect.bisect_right([s.start for s in self._plan], now)
        self._plan = [s for s in self._plan[:keep] if s.start < now] + segments

    def _within_max(self, label: str, rate: float, *, signed: bool = False) -> float:
        rate = require_finite(f"table {label}", rate, "rad/s")
        if not signed and rate <= 0.0:
            raise InputError(f"table {label} {rate!r} rad/s must be > 0")
        if abs(rate) > self.max_rate:
            raise InputError(
                f"table {label} {rate!r} rad/s exceeds the maximum rate {self.max_rate!r} rad/s"
            )
        return rate

    def _require_servo(self, what: str) -> None:
        if not self.servo:
            raise InputError(f"table {what} refused: the servo is off (switch it on first)")


# ---------------------------------------------------------------------------------------
# Generator


class SweepKind(enum.StrEnum):
    """Sweep law of the generator."""

    LINEAR = "linear"
    LOG = "log"


@dataclass(frozen=True)
class _Sweep:
    kind: SweepKind
    start: float
    stop: float
    period: float
    continuous: bool

    def phase(self, elapsed: np.ndarray) -> np.ndarray:
        """Phase (rad) after ``elapsed`` s of one sweep (0 <= elapsed <= period)."""
        if self.kind is SweepKind.LINEAR:
            slope = (self.stop - self.start) / self.period
            return 2.0 * math.pi * (self.start + 0.5 * slope * elapsed) * elapsed
        ratio = math.log(self.stop / self.start)
        if ratio == 0.0:
            return 2.0 * math.pi * self.start * elapsed
        growth = np.expm1(ratio * elapsed / self.period)
        return 2.0 * math.pi * self.start * self.period / ratio * growth

    def frequency(self, elapsed: np.ndarray) -> np.ndarray:
        """Frequency (Hz) after ``elapsed`` s of one sweep."""
        fraction = elapsed / self.period
        if self.kind is SweepKind.LINEAR:
            return self.start + (self.stop - self.start) * fraction
        return self.start * (self.stop / self.start) ** fraction


class Generator:
    """A sine generator with linear and log sweeps; v(t) = offset + (Vpp / 2) sin(phase(t)).

    The phase is continuous through every change. A continuous sweep repeats from its
    start frequency; a single sweep waits at the start frequency for :meth:`trigger`,
    runs once and returns to the start frequency (the DS345's behaviour is [unknown]).
    Only the sine waveform is modelled.
    """

    def __init__(self, settings: GeneratorSettings, now: Callable[[], float]) -> None:
        self.limits = settings
        self._now = now
        self.frequency = 1000.0
        self.amplitude = settings.min_amplitude
        self.offset = 0.0
        self.sweep: _Sweep | None = None
        self._anchor, self._anchor_phase = 0.0, 0.0
        self._sweep_start: float | None = None

    def set_frequency(self, frequency: float) -> None:
        """Carrier frequency, Hz; while a sweep is set it takes effect when modulation is off."""
        frequency = self._checked_frequency("frequency", frequency)
        if self.sweep is None:
            self._reanchor()
        self.frequency = frequency

    def set_amplitude(self, amplitude: float) -> None:
        """Amplitude, V peak-to-peak, within the generator's limits."""
        limits = self.limits
        amplitude = require_finite("generator amplitude", amplitude, "Vpp")
        if not limits.min_amplitude <= amplitude <= limits.max_amplitude:
            raise InputError(
                f"generator amplitude {amplitude!r} Vpp is outside {limits.min_amplitude!r} to "
                f"{limits.max_amplitude!r} Vpp"
            )
        self.amplitude = amplitude

    def set_offset(self, offset: float) -> None:
        """DC offset, V."""
        offset = require_finite("generator offset", offset, "V")
        if abs(offset) > self.limits.max_offset:
            raise InputError(
                f"generator offset {offset!r} V exceeds +-{self.limits.max_offset!r} V"
            )
        self.offset = offset

    def sine(self, frequency: float, amplitude: float, offset: float = 0.0) -> None:
        """A sine of ``frequency`` Hz, ``amplitude`` Vpp, ``offset`` V; any sweep stops."""
        self.modulation_off()
        self.set_frequency(frequency)
        self.set_amplitude(amplitude)
        self.set_offset(offset)

    def set_sweep(
        self, kind: SweepKind, start: float, stop: float, rate: float, *, continuous: bool
    ) -> None:
        """Sweep from ``start`` to ``stop`` Hz, ``rate`` sweeps per second (Hz).

        A continuous sweep starts now; a single sweep waits for :meth:`trigger`.
        """
        start = self._checked_frequency("sweep start", start)
        stop = self._checked_frequency("sweep stop", stop)
        rate = require_positive("sweep rate", rate, "Hz")
        self._reanchor()
        self.sweep = _Sweep(SweepKind(kind), start, stop, 1.0 / rate, continuous)
        self._sweep_start = self._now() if continuous else None

    def trigger(self) -> None:
        """Start a single sweep now."""
        if self.sweep is None or self.sweep.continuous:
            raise InputError("generator trigger refused: no single sweep is set up")
        self._reanchor()
        self._sweep_start = self._now()

    def modulation_off(self) -> None:
        """Stop any sweep; the carrier stays on at the carrier frequency."""
        self._reanchor()
        self.sweep, self._sweep_start = None, None

    def safe_state(self) -> None:
        """Sweep off, minimum amplitude, zero offset."""
        self.modulation_off()
        self.amplitude, self.offset = self.limits.min_amplitude, 0.0

    @property
    def sweep_done(self) -> bool:
        """A single sweep has run to its end (or none is running)."""
        if self.sweep is None or self._sweep_start is None:
            return True
        return not self.sweep.continuous and self._now() >= self._sweep_start + self.sweep.period

    def output(self, times: np.ndarray) -> np.ndarray:
        """Output voltage at ``times`` (s, not before the last change), V."""
        return self.offset + 0.5 * self.amplitude * np.sin(self.phase(np.asarray(times, float)))

    def instantaneous_frequency(self, times: np.ndarray) -> np.ndarray:
        """Frequency of the output at ``times``, Hz."""
        times = np.asarray(times, dtype=float)
        if self.sweep is None:
            return np.full_like(times, self.frequency)
        elapsed, running = self._sweep_time(times)
        return np.where(running, self.sweep.frequency(elapsed), self.sweep.start)

    def phase(self, times: np.ndarray) -> np.ndarray:
        """Phase of the output sine at ``times`` (s, not before the last change), rad."""
        if self.sweep is None:
            return self._anchor_phase + 2.0 * math.pi * self.frequency * (times - self._anchor)
        sweep = self.sweep
        idle = 2.0 * math.pi * sweep.start
        if self._sweep_start is None:
            return self._anchor_phase + idle * (times - self._anchor)
        lead = self._anchor_phase + idle * (self._sweep_start - self._anchor)
        into = times - self._sweep_start
        full = float(sweep.phase(np.array(sweep.period)))
        if sweep.continuous:
            cycles = np.floor(into / sweep.period)
            return lead + cycles * full + sweep.phase(into - cycles * sweep.period)
        within = np.minimum(into, sweep.period)
        return lead + sweep.phase(within) + idle * (into - within)

    def _sweep_time(self, times: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        if self._sweep_start is None:
            return np.zeros_like(times), np.zeros(times.shape, bool)
        into = times - self._sweep_start
        if self.sweep.continuous:
            return np.mod(into, self.sweep.period), np.ones(times.shape, bool)
        return into, into < self.sweep.period

    def _reanchor(self) -> None:
        now = self._now()
        self._anchor_phase = float(self.phase(np.array(now)))
        self._anchor = now

    def _checked_frequency(self, label: str, frequency: float) -> float:
        frequency = require_positive(f"generator {label}", frequency, "Hz")
        if frequency > self.limits.max_frequency:
            raise InputError(
                f"generator {label} {frequency!r} Hz exceeds {self.limits.max_frequency!r} Hz"
            )
        return frequency


# ---------------------------------------------------------------------------------------
# Shaker


class Shaker:
    """The shaker's drive (off, white noise, sine) through the beam to a rate fluctuation.

    The noise drive is white, RMS ``level`` V, held over each DAQ sample (so band-limited
    to half the sample rate); the beam (:class:`~sim_backends.config.ShakerSettings`) is
    integrated exactly for that held input, and its state rings on through mode changes;
    once off and rung down below :data:`BEAM_AT_REST` the beam is at rest (exactly zero),
    so the ring's constant-rate path applies again.
    """

    def __init__(
        self,
        settings: ShakerSettings,
        step: float,
        substeps: int,
        rng: np.random.Generator,
        now: Callable[[], float],
    ) -> None:
        self.max_level = settings.max_level
        self._now, self._substeps, self._step = now, substeps, step
        self._draws = NormalStream([rng])
        self._state = ShakerState(ShakerMode.OFF)
        self._waveform: tuple[np.ndarray, float] | None = None
        wb = 2.0 * math.pi * settings.beam_frequency_hz
        system = np.zeros((3, 3))
        system[0, 1] = 1.0
        system[1] = [
            -wb * wb,
            -2.0 * settings.beam_damping_ratio * wb,
            settings.coupling_gain * wb * wb,
        ]
        full, half = expm(system * step), expm(system * 0.5 * step)
        maps = full[:2, :2], full[:2, 2], half[:2, :2], half[:2, 2]
        self._step_matrix, self._step_input, self._half_matrix, self._half_input = (
            forced.kernel_array(part) for part in maps
        )
        self._beam = np.zeros(2)

    def off(self) -> None:
        """Stop shaking (the beam rings down)."""
        self._waveform = None
        self._state = ShakerState(ShakerMode.OFF, since=self._now())

    def white_noise(self, level: float) -> None:
        """White-noise drive of RMS ``level`` V."""
        self._waveform = None
        self._state = ShakerState(ShakerMode.WHITE_NOISE, self._level(level), since=self._now())

    def sine(self, frequency: float, level: float) -> None:
        """Sine drive of ``frequency`` Hz and peak ``level`` V."""
        frequency = require_positive("shaker frequency", frequency, "Hz")
        self._waveform = None
        self._state = ShakerState(ShakerMode.SINE, self._level(level), frequency, self._now())

    def play(self, volts: np.ndarray, rate: float, state: ShakerState) -> None:
        """Drive with ``volts`` (V, one per 1 / ``rate`` s) repeated from now: an analog output.

        ``state`` is what the shaker reports meanwhile (what the waveform is meant to be).
        A single value holds the drive at that voltage.
        """
        volts = np.asarray(volts, dtype=float).ravel()
        peak = float(np.max(np.abs(volts))) if volts.size else 0.0
        if not (volts.size and np.isfinite(peak)):
            raise InputError("an analog-output waveform needs at least one finite value")
        if peak == 0.0:
            self.off()
            return
        self._waveform = (volts, require_positive("output rate", rate, "Hz"))
        self._state = replace(state, since=self._now())

    def state(self) -> ShakerState:
        """Mode, level, frequency and the time (s, world time) it was set."""
        return self._state

    def fluctuation(self, start: float, samples: int) -> tuple[np.ndarray, np.ndarray]:
        """Rate fluctuation (rad/s) and its derivative (rad/s^2) at the step midpoints.

        Covers ``samples`` DAQ samples (``samples * substeps`` ring steps) from ``start`` s.
        """
        drive = self.drive(start, samples)
        if drive is None:
            steps = samples * self._substeps
            return np.zeros(steps), np.zeros(steps)
        middle, beam = held_input_midpoints(*self.beam_maps, drive, self._beam)
        self.settle(beam)
        return middle[:, 0], middle[:, 1]

    def drive(self, start: float, samples: int) -> np.ndarray | None:
        """The drive (V) held over each ring step of ``samples`` DAQ samples from ``start`` s.

        None while the shaker is off and its beam at rest (no fluctuation at all).
        """
        steps = samples * self._substeps
        state = self._state
        if state.mode is ShakerMode.OFF and not self._beam.any():
            return None
        if self._waveform is not None:
            volts, rate = self._waveform
            times = start + self._step * np.arange(steps) - state.since
            return volts[np.floor(times * rate + 1e-9).astype(np.int64) % volts.size]
        if state.mode is ShakerMode.WHITE_NOISE:
            return np.repeat(state.level * self._draws.take(samples)[0], self._substeps)
        if state.mode is ShakerMode.SINE:
            times = start + self._step * np.arange(steps) - state.since
            return state.level * np.sin(2.0 * math.pi * state.frequency * times)
        return np.zeros(steps)

    @property
    def beam_maps(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """The beam's exact maps for a held drive: whole step (2 x 2, 2), half step (2 x 2, 2)."""
        return self._step_matrix, self._step_input, self._half_matrix, self._half_input

    @property
    def beam(self) -> np.ndarray:
        """A copy of the beam's state: rate fluctuation (rad/s) and its derivative (rad/s^2)."""
        return self._beam.copy()

    def settle(self, beam: np.ndarray) -> None:
        """Take the beam's state after a run of steps; off and rung down, it is at rest (zero)."""
        if self._state.mode is ShakerMode.OFF and np.all(np.abs(beam) < BEAM_AT_REST):
            beam = np.zeros(2)
        self._beam = beam

    def _level(self, level: float) -> float:
        level = require_non_negative("shaker level", level, "V")
        if level > self.max_level:
            raise InputError(f"shaker level {level!r} V exceeds {self.max_level!r} V")
        return level


# ---------------------------------------------------------------------------------------
# Ring, excitation and probes


class Ring:
    """The calibrated macro ring with its point mass: model matrices and its integrator."""

    def __init__(self, settings: RigSettings) -> None:
        ring = settings.ring
        self.geometry = calibrate_radial_support(preset("macro"), ring.frequency_hz)
        self.constants = ring_constants(self.geometry)
        self.damping_ratio = ring.damping_ratio
        self._step, self._rate_derivative_terms = settings.step, ring.rate_derivative_terms
        self.point_mass_share = ring.point_mass_share
        self.set_point_mass(ring.point_mass_fraction, ring.point_mass_angle)
        self.state = np.zeros(4)

    def set_point_mass(self, fraction: float, angle: float) -> None:
        """Put a point mass of ``fraction`` of the ring's mass at ``angle`` rad (0: none).

        It weighs ``fraction / point_mass_share`` of the mode's mass. The ring's state
        (its vibration) carries over: placing a mass by hand on a ringing shell changes
        its matrices, not its displacement.
        """
        require_non_negative("point-mass fraction", fraction)
        require_finite("point-mass angle", angle, "rad")
        self.point_mass = (float(fraction), float(angle))
        modal = fraction / self.point_mass_share
        self.mass_matrix = point_mass_matrix(modal, angle, mode=self.geometry.mode)
        self.integrator = ForcedRing(
            self.constants,
            self.damping_ratio,
            self._step,
            mass_matrix=self.mass_matrix,
            rate_derivative_terms=self._rate_derivative_terms,
        )
        #: The integrator's (A0 .. A3, B, scale) for the compiled kernels.
        self.kernel_arrays = self.integrator.kernel_arrays()

    def system(self, rate: float) -> ModalSystem:
        """The ring's ModalSystem at a constant ``rate`` rad/s (damping as integrated)."""
        return modal_system(
            self.constants,
            rate=rate,
            damping_ratio=self.damping_ratio,
            mass_matrix=self.mass_matrix,
            damping_frequencies=self.integrator.damping_frequencies,
        )


class Excitation:
    """Generator volts -> amplifier -> magnets -> modal force [F1, F2], m/s^2 per V."""

    def __init__(self, ring: Ring, settings: RigSettings) -> None:
        excitation = settings.excitation
        newtons_per_volt = excitation.amplifier_gain * excitation.force_constant
        self.modal_force_per_volt = sum(
            modal_force(ring.geometry, newtons_per_volt, angle)
            for angle in excitation.magnet_angles
        )

    def forces(self, volts: np.ndarray) -> np.ndarray:
        """Modal forces (N, 2) for generator voltages (N,) V."""
        return volts[:, None] * self.modal_force_per_volt


class Probes:
    """Probe voltages from the modal displacements: u_r averaged over each probe's spot.

    For the n-th mode the average of u_r = q1 cos n theta + q2 sin n theta over
    +-delta about the probe angle is sinc(n delta) times its value at the angle: a finite
    spot weakens the signal but does not mix the modes, so a probe exactly at a node of
    q1 sees q2 only (an angle error, a mass or rotation is what brings q1 in).
    """

    def __init__(
        self, probes: tuple[ProbeSettings, ...], mode: int, rngs: list[np.random.Generator]
    ) -> None:
        self.settings = probes
        self._draws = NormalStream(rngs)
        rows = []
        for probe in probes:
            spot = mode * probe.spot_half_angle
            average = math.sin(spot) / spot if spot else 1.0
            angle = mode * probe.angle
            rows.append(average * np.array([math.cos(angle), math.sin(angle)]))
        self._shape = np.array(rows)
        self._sensitivity = np.array([probe.sensitivity for probe in probes])
        self._nonlinearity = np.array([probe.nonlinearity for probe in probes])
        self._offset = np.array([probe.offset for probe in probes])
        self._noise = np.array([probe.noise for probe in probes])
        self.coefficients = np.column_stack(
            [self._shape, self._sensitivity, self._nonlinearity, self._offset, self._noise]
        )
        """Per probe: shape (2), sensitivity (V/m), non-linearity (1/m), offset (V), noise (V)."""

    @property
    def names(self) -> tuple[str, ...]:
        """Channel names of the probes."""
        return tuple(probe.name for probe in self.settings)

    def draws(self, count: int) -> np.ndarray:
        """The next ``count`` unit normal draws of each probe's noise, (probes, count)."""
        return self._draws.take(count)

    def volts(self, displacements: np.ndarray, draws: np.ndarray | None = None) -> np.ndarray:
        """Probe voltages (N, probes), V, for modal displacements [q1, q2] (N, 2), m.

        volts = sensitivity (d + nonlinearity d^2) + offset + noise, with d the radial
        deflection averaged over the probe's spot (m) and the noise the probe's RMS times
        ``draws`` (probes, N; the next of :meth:`draws` if None).
        """
        deflection = displacements @ self._shape.T
        sensed = deflection + self._nonlinearity * deflection**2
        clean = sensed * self._sensitivity + self._offset
        draws = self.draws(len(clean)) if draws is None else draws
        return clean + draws.T * self._noise


# ---------------------------------------------------------------------------------------
# World


@dataclass(frozen=True, eq=False)
class Samples:
    """Samples of every channel: probes in settings order, then the excitation reference.

    Attributes:
        start_index: index of the first sample (time start_index / rate, s).
        rate: sample rate, Hz.
        channels: channel names.
        volts: (samples x channels) voltages, V.
    """

    start_index: int
    rate: float
    channels: tuple[str, ...]
    volts: np.ndarray


@dataclass(frozen=True)
class Truth:
    """What the model knows about itself at a table rate (what ``labgyro sim info`` prints).

    Attributes:
        rate: table rate, rad/s.
        natural_frequencies_hz: undamped natural frequencies, Hz, lower first.
        drive_resonance_hz: peak of the drive receptance |H11|, Hz.
        calibration_hz: stationary frequency the ring is calibrated to, Hz.
        damping_ratio: zeta.
        point_mass_fraction, point_mass_angle: the mass anomaly (fraction, rad).
        point_mass_share: the modal share of the ring's mass a point mass is weighed against.
        probes: the probes' settings.
    """

    rate: float
    natural_frequencies_hz: NaturalFrequencies
    drive_resonance_hz: float
    calibration_hz: float
    damping_ratio: float
    point_mass_fraction: float
    point_mass_angle: float
    point_mass_share: float
    probes: tuple[ProbeSettings, ...]


EXCITATION_CHANNEL = "excitation"
#: The shaker's drive while it is off and at rest: no beam steps.
_NO_DRIVE = np.zeros(0)


class World:
    """The rig on one clock: ``table``, ``generator``, ``shaker``, ``ring``, probes.

    Instruments call the parts' methods; :meth:`advance` integrates everything over time.
    Each of :attr:`after_advance` is called with the world time (s) after every advance,
    on the advancing thread (out-of-band faults at a rig time): it must return at once.
    """

    def __init__(self, settings: RigSettings | None = None, *, clock: Clock | None = None):
        self.settings = settings = settings or RigSettings()
        self.clock = clock or FastClock()
        self._step_index = 0
        streams = np.random.SeedSequence(settings.seed).spawn(1 + len(settings.probes))
        rngs = [np.random.default_rng(stream) for stream in streams]
        self.table = Table(settings.table, self._now)
        self.generator = Generator(settings.generator, self._now)
        self.shaker = Shaker(settings.shaker, settings.step, settings.substeps, rngs[0], self._now)
        self.ring = Ring(settings)
        self.excitation = Excitation(self.ring, settings)
        self.probes = Probes(settings.probes, self.ring.geometry.mode, rngs[1:])
        self._channels = (*self.probes.names, EXCITATION_CHANNEL)
        self._offsets: dict[int, tuple[np.ndarray, np.ndarray]] = {}
        self.after_advance: list[Callable[[float], None]] = []

    @property
    def time(self) -> float:
        """World time, s."""
        return self._step_index * self.settings.step

    @property
    def sample_index(self) -> int:
        """Index of the next sample :meth:`advance` returns."""
        return self._step_index // self.settings.substeps

    @property
    def channels(self) -> tuple[str, ...]:
        """Channel names of :class:`Samples`: the probes, then ``excitation``."""
        return self._channels

    def _now(self) -> float:
        return self.time

    def advance(self, duration: float) -> Samples:
        """Move time on by ``duration`` s (rounded to whole samples); the samples taken."""
        duration = require_non_negative("advance duration", duration, "s")
        return self.advance_samples(round(duration * self.settings.sample_rate))

    def run_until(self, time: float) -> Samples:
        """Advance to world time ``time`` s (rounded to a sample); not into the past."""
        time = require_finite("run-until time", time, "s")
        if time < self.time:
            raise InputError(f"run-until time {time!r} s is before the world time {self.time!r} s")
        return self.advance(time - self.time)

    def advance_samples(self, count: int) -> Samples:
        """Take ``count`` samples (one every 1 / sample_rate s) and move time past them."""
        if not (isinstance(count, int) and count >= 0):
            raise InputError(f"sample count {count!r} must be an integer >= 0")
        start = self.sample_index
        self.clock.pace(self.time)
        chunks = [
            self._chunk(min(CHUNK_SAMPLES, count - done)) for done in range(0, count, CHUNK_SAMPLES)
        ]
        if len(chunks) == 1:
            volts = chunks[0]
        else:
            volts = np.vstack(chunks) if chunks else np.zeros((0, len(self.channels)))
        self.clock.pace(self.time)
        for listener in list(self.after_advance):
            listener(self.time)
        return Samples(start, self.settings.sample_rate, self.channels, volts)

    def truth(self, rate: float = 0.0) -> Truth:
        """The model's natural frequencies and drive resonance at ``rate`` rad/s, and its setup."""
        rate = require_finite("table rate", rate, "rad/s")
        system = self.ring.system(rate)
        hertz = 1.0 / (2.0 * math.pi)
        low, high = natural_frequencies(system)
        ring = self.settings.ring
        resonance = drive_resonance(system) * hertz if ring.damping_ratio else math.nan
        return Truth(
            rate=rate,
            natural_frequencies_hz=NaturalFrequencies(low * hertz, high * hertz),
            drive_resonance_hz=resonance,
            calibration_hz=ring.frequency_hz,
            damping_ratio=ring.damping_ratio,
            point_mass_fraction=self.ring.point_mass[0],
            point_mass_angle=self.ring.point_mass[1],
            point_mass_share=self.ring.point_mass_share,
            probes=self.settings.probes,
        )

    def safe_state(self) -> None:
        """Table stopping, generator at minimum amplitude, shaker off."""
        self.table.stop()
        self.generator.safe_state()
        self.shaker.off()

    def _chunk(self, samples: int) -> np.ndarray:
        substeps, step = self.settings.substeps, self.settings.step
        steps = samples * substeps
        start = self.time
        if steps not in self._offsets:
            if len(self._offsets) > 8:  # a few block lengths recur; the rest need not be kept
                self._offsets.clear()
            offsets = step * np.arange(steps + 1)
            self._offsets[steps] = offsets, offsets[:-1] + 0.5 * step
        boundaries, midpoints = (start + offsets for offsets in self._offsets[steps])
        rates, accelerations = self.table.rate(midpoints)
        drive = self.generator.output(boundaries)
        draws = self.probes.draws(samples)
        ring, shaker, probes = self.ring, self.shaker, len(self.probes.settings)
        kernel = self._compiled_block(rates, accelerations, drive, draws)
        if kernel is not None:
            volts = np.empty((samples, probes + 1))
            beam_drive, beam = shaker.drive(start, samples), shaker.beam
            ring.state = np.array(ring.state, dtype=float)
            beam_drive = _NO_DRIVE if beam_drive is None else beam_drive
            rates, accelerations, beam_drive, drive, draws = map(
                forced.kernel_array, (rates, accelerations, beam_drive, drive, draws)
            )
            kernel.propagate_sampled(
                *ring.kernel_arrays, step, substeps, ring.state, rates, accelerations,
                shaker.beam_maps, beam_drive, beam, drive, self.excitation.modal_force_per_volt,
                self.probes.coefficients, draws, volts,
            )  # fmt: skip
            if beam_drive.size:
                shaker.settle(beam)
        else:
            fluctuation, derivative = shaker.fluctuation(start, samples)
            rates, accelerations = rates + fluctuation, accelerations + derivative
            forces = self.excitation.forces(drive)
            states = ring.integrator.propagate(ring.state, rates, forces, accelerations)
            taken = np.vstack([ring.state, states[substeps - 1 : -1 : substeps]])
            ring.state = states[-1]
            probe_volts = self.probes.volts(taken[:, 0::2], draws)
            volts = np.column_stack([probe_volts, drive[:-1:substeps]])
        self._step_index += steps
        self.table.prune()
        return volts

    def _compiled_block(self, rates, accelerations, drive, draws):
        """The compiled kernels for this chunk's steps and samples, or None (numpy steps)."""
        ring, shaker, substeps = self.ring, self.shaker, self.settings.substeps
        probes = self.probes.coefficients
        return forced.compiled_after_warm_up(
            rates.size,
            "propagate_sampled",
            lambda k: k.propagate_sampled(
                *ring.kernel_arrays, self.settings.step, substeps, np.array(ring.state, float),
                *map(forced.kernel_array, (rates[:substeps], accelerations[:substeps])),
                shaker.beam_maps, np.zeros(substeps), shaker.beam,
                forced.kernel_array(drive[: substeps + 1]), self.excitation.modal_force_per_volt,
                probes, forced.kernel_array(draws[:, :1]), np.empty((1, len(probes) + 1)),
            ),
        )  # fmt: skip
