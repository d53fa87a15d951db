"""The resonance-tracking loop as a step: at one table rate, lock the drive to a mode and hold.

Every ``interval_s`` the step takes the last ``window_cycles`` whole drive cycles of the
probes and the excitation channel from the acquisition, computes the tracked wave's
phase error and the anti-nodal amplitude (:mod:`labgyro.analysis.phase_lock`), and
retunes the generator (:meth:`drivers.interfaces.FunctionGenerator.retune`, through the
rig: STOP's latch and the driver's limits see every update):

    f <- clip(f + zeta f [Kp (x_k - x_(k-1)) + Ki x_k]),   x = tan(phase error), clipped
    V <- clip(V exp[Kp (z_k - z_(k-1)) + Ki z_k]),         z = ln(set point / amplitude)

Each update is a ``loop`` record of the run's event log (:meth:`Session.log_record`):
its sample index, time, rate, frequency, phase error, natural-frequency estimate,
amplitude, the command sent and the lock state. Locked (the phase error within the band
for ``lock_updates`` updates), the step holds for ``hold_updates`` more and marks them
as a ``tracking`` segment, once the amplitude has settled too (within ``amplitude_band``
for ``lock_updates`` updates); a loss of lock is noted and the loop acquires again with a
new ``lock_timeout_s``. No hold within it: a ``tracked`` record says so, and the step
fails (the run keeps its data) or, without ``require_lock``, the run goes on.

Where it starts: the last command of the previous step, or the start drive; from the
second locked rate on, the frequency extrapolated along the line through the last two
tracked rates.
"""

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from drivers.interfaces import InterlockError
from labgyro.analysis.loop_model import LoopTiming, Margins, margins
from labgyro.analysis.phase_lock import (
    Gains,
    LockState,
    amplitude_error,
    detuning,
    lock_states,
    natural_frequency,
    phase_error,
    pi_step,
    travelling_wave,
    window_response,
)
from labgyro.rig_config import Limits
from protocols.session import Session
from protocols.steps import Step, excitation_problems

#: Updates a lock is expected to take, for the plan's duration (the simulated rig's
#: ring at zeta 0.005, 0.1 Hz off, locks in 15 to 20; manuals/theory.md).
EXPECTED_LOCK_UPDATES = 20
#: What the modes are called by the travelling-wave sign of :func:`travelling_wave`.
MODES = {"lower": 1, "upper": -1, "antinode": 0}
#: The delay the loop's model assumes from a window's end to its command acting, s: the
#: DAQ's 0.1 s blocks (a window ends when its block arrives) and the serial exchanges.
MODEL_DELAY_S = 0.1


@dataclass(frozen=True)
class LoopSettings:
    """What the loop holds, how, and within which bounds (SI).

    Attributes:
        mode: ``lower``, ``upper`` (the travelling wave antinode +- j node that is lower
            or upper at positive rates on the simulated rig) or ``antinode`` (that probe alone).
        resonance_phase_rad: the response's phase at resonance against the excitation.
        set_point: the anti-nodal amplitude held, the channel's unit (peak).
        damping_ratio: the loop's model of the mode: its half-bandwidth is zeta f.
        interval_s: time between updates, s.
        window_cycles: whole drive cycles demodulated at each update.
        phase_gains, amplitude_gains: the two PIs (per update, model units).
        lock_band_rad: the phase error's band for lock, rad.
        lock_updates: consecutive updates within the band that make a lock.
        amplitude_band: the relative amplitude error within which (for ``lock_updates``
            updates, once locked) the amplitude loop counts as settled: the hold starts.
        lock_timeout_s: rig time allowed for a lock (and for each re-lock), s.
        hold_updates: updates recorded once locked.
        frequency_bounds: (lowest, highest) frequency the loop may command, Hz.
        amplitude_bounds: (lowest, highest) amplitude it may command, V peak-to-peak.
        antinode, node: the probe channels.
        require_lock: a rate without lock fails the run (else it is recorded as unlocked).
    """

    mode: str
    resonance_phase_rad: float
    set_point: float
    damping_ratio: float
    interval_s: float
    window_cycles: int
    phase_gains: Gains
    amplitude_gains: Gains
    lock_band_rad: float
    lock_updates: int
    amplitude_band: float
    lock_timeout_s: float
    hold_updates: int
    frequency_bounds: tuple[float, float]
    amplitude_bounds: tuple[float, float]
    antinode: str = "antinode"
    node: str = "node"
    require_lock: bool = True

    @property
    def sign(self) -> int:
        """The travelling-wave sign of :attr:`mode`."""
        return MODES[self.mode]

    def window_s(self, frequency_hz: float) -> float:
        """The window at ``frequency_hz``: ``window_cycles`` whole cycles, s."""
        return self.window_cycles / frequency_hz

    def model(self, frequency_hz: float) -> tuple[Margins, Margins]:
        """The sampled model's margins of the phase and the amplitude loop at ``frequency_hz``
        (the plant's lag 1 / (2 pi zeta f) from the loop's damping ratio; its gain 1)."""
        timing = LoopTiming(
            self.interval_s,
            min(self.window_s(frequency_hz), self.interval_s),
            min(MODEL_DELAY_S, 0.5 * self.interval_s),
            1.0 / (2.0 * math.pi * self.damping_ratio * frequency_hz),
        )
        return tuple(  # type: ignore[return-value]
            margins(timing, gains.proportional, gains.integral)
            for gains in (self.phase_gains, self.amplitude_gains)
        )

    def model_text(self, frequency_hz: float) -> str:
        """The model's margins, for the dry run's listing."""
        parts = []
        for name, m in zip(("phase", "amplitude"), self.model(frequency_hz), strict=True):
            parts.append(
                f"{name} loop gain margin {m.gain_margin:.3g}, phase margin "
                f"{m.phase_margin_deg:.3g} deg, e-fold decay in {m.decay_updates:.3g} updates"
            )
        return f"model at zeta {self.damping_ratio:g}: " + "; ".join(parts)

    def bounds_text(self) -> str:
        """The loop's command bounds, for the dry run's listing."""
        (f_low, f_high), (v_low, v_high) = self.frequency_bounds, self.amplitude_bounds
        return (
            f"frequency within {f_low:.6g} to {f_high:.6g} Hz, amplitude within "
            f"{v_low:.6g} to {v_high:.6g} Vpp"
        )

    def problems(self, limits: Limits) -> list[str]:
        """The bounds against the rig's limits, the window against the interval, and the
        gains against the loop's model (bounds are checked non-empty by the protocol)."""
        f_low, f_high = self.frequency_bounds
        found = excitation_problems((f_low, f_high), self.amplitude_bounds[1], limits)
        if self.window_s(f_low) > self.interval_s:
            found.append(
                f"{self.window_cycles} cycles at the loop's lowest frequency {f_low:g} Hz take "
                f"{self.window_s(f_low):.3g} s, longer than the update interval "
                f"{self.interval_s:g} s"
            )
            return found
        for name, m in zip(("phase", "amplitude"), self.model(f_low), strict=True):
            if not m.spectral_radius < 1.0:
                found.append(
                    f"the {name} loop's gains are unstable in the loop's model at damping "
                    f"ratio {self.damping_ratio:g} (closed-loop radius {m.spectral_radius:.3g} "
                    f">= 1): lower {name}_kp and {name}_ki (manuals/theory.md)"
                )
        return found


@dataclass(frozen=True)
class Track(Step):
    """Lock to the mode at table rate ``rate`` (rad/s), hold, record (see module doc).

    ``start``: the drive (Hz, V pp) when no earlier step has commanded one.
    """

    rate: float
    settings: LoopSettings
    start: tuple[float, float]

    @property
    def description(self) -> str:
        s = self.settings
        return (
            f"loop at {math.degrees(self.rate):g} deg/s: {s.mode} mode to "
            f"{math.degrees(s.resonance_phase_rad):g} deg, anti-node to {s.set_point:.4g} "
            f"(peak); {s.bounds_text()}; lock within +-{math.degrees(s.lock_band_rad):.3g} deg "
            f"for {s.lock_updates} updates in {s.lock_timeout_s:g} s, then hold "
            f"{s.hold_updates} updates of {s.interval_s:g} s; "
            f"{s.model_text(sum(s.frequency_bounds) / 2.0)}"
        )

    def problems(self, limits: Limits) -> list[str]:
        return self.settings.problems(limits)

    def duration(self, limits: Limits) -> float:
        return (EXPECTED_LOCK_UPDATES + self.settings.hold_updates) * self.settings.interval_s

    def perform(self, session: Session) -> None:
        loop = _Loop(session, self.rate, self.settings, *self._start(session))
        loop.run()

    def _start(self, session: Session) -> tuple[float, float]:
        """Where this rate starts: the last command, the frequency extrapolated from the
        last two locked rates, within the bounds."""
        commands = session.records("loop")
        if commands:
            frequency = commands[-1]["loop"]["command_frequency_hz"]
            amplitude = commands[-1]["loop"]["command_amplitude_vpp"]
        else:
            frequency, amplitude = self.start
        locked = [r["tracked"] for r in session.records("tracked") if r["tracked"]["locked"]]
        if len(locked) >= 2 and locked[-1]["rate"] != locked[-2]["rate"]:
            (r1, f1), (r2, f2) = ((t["rate"], t["frequency_hz"]) for t in locked[-2:])
            frequency = f2 + (f2 - f1) / (r2 - r1) * (self.rate - r2)
        return _clip(frequency, self.settings.frequency_bounds), amplitude


class _Loop:
    """One run of the loop at one rate (the state of :meth:`Track.perform`)."""

    def __init__(
        self, session: Session, rate: float, settings: LoopSettings, frequency: float, vpp: float
    ) -> None:
        self.session, self.rate, self.s = session, rate, settings
        self.frequency, self.vpp = frequency, vpp
        names = session.channel_names
        self.columns = [names.index(settings.antinode), names.index(settings.node)]
        self.excitation = names.index("excitation")
        self.errors: list[float] = []
        self.previous = (0.0, 0.0)  # the last detuning and amplitude error
        self.state = LockState.ACQUIRING
        self.losses = 0
        self.settled = 0  # consecutive updates with the amplitude within its band
        self.held: list[dict[str, Any]] = []

    def run(self) -> None:
        session, s = self.session, self.s
        session.rig.generator.retune(self.frequency, self.vpp)
        session.note(
            f"loop at {math.degrees(self.rate):g} deg/s starts at {self.frequency:.6f} Hz, "
            f"{self.vpp:.4g} Vpp"
        )
        started = session.index
        deadline = started + round(s.lock_timeout_s * session.rate)
        while True:
            record = self.update()
            state = LockState(record["state"])
            if state is LockState.LOCKED:
                if self.state is not LockState.LOCKED:
                    session.note(self._locked_note(record, started))
                if self.settled >= s.lock_updates:
                    self.held.append(record)
                if len(self.held) >= s.hold_updates:
                    return self._finish(True, started)
            elif self.state is LockState.LOCKED:  # just lost
                self.losses += 1
                self.held = []
                deadline = session.index + round(s.lock_timeout_s * session.rate)
                session.note(
                    f"loop at {math.degrees(self.rate):g} deg/s LOST LOCK at {record['t_s']:.1f} s "
                    f"(phase error {math.degrees(record['phase_error_rad']):.2f} deg); acquiring"
                )
            self.state = state
            if not self.held and session.index >= deadline:
                return self._finish(False, started)

    def update(self) -> dict[str, Any]:
        """Wait one interval, demodulate its last window, retune; the loop record."""
        session, s = self.session, self.s
        first, data = session.collect(s.interval_s)
        samples = data.shape[0]
        window = min(round(s.window_s(self.frequency) * session.rate), data.shape[0])
        part = data[-window:]
        response = window_response(part[:, self.columns], part[:, self.excitation], session.rate)
        antinode, node = response.responses
        error = phase_error(travelling_wave(antinode, node, s.sign), s.resonance_phase_rad)
        amplitude = float(response.amplitudes[0])
        x, z = detuning(error), amplitude_error(amplitude, s.set_point)
        self.errors.append(error)
        within = abs(amplitude / s.set_point - 1.0) <= s.amplitude_band
        self.settled = self.settled + 1 if within else 0
        state = lock_states(self.errors, s.lock_band_rad, s.lock_updates)[-1]
        estimate = natural_frequency(self.frequency, error, s.damping_ratio)
        step = self.frequency * s.damping_ratio * pi_step(x, self.previous[0], s.phase_gains)
        frequency = _clip(self.frequency + step, s.frequency_bounds)
        vpp = _clip(
            self.vpp * math.exp(pi_step(z, self.previous[1], s.amplitude_gains)), s.amplitude_bounds
        )
        session.rig.generator.retune(frequency, vpp)
        end = first + samples
        record = {
            "index": end,
            "window": window,
            "t_s": end / session.rate,
            "rate": self.rate,
            "frequency_hz": self.frequency,
            "amplitude_vpp": self.vpp,
            "phase_error_rad": error,
            "natural_frequency_hz": estimate,
            "amplitude": amplitude,
            "amplitude_relative_error": amplitude / s.set_point - 1.0,
            "command_frequency_hz": frequency,
            "command_amplitude_vpp": vpp,
            "at_bound": frequency in s.frequency_bounds or vpp in s.amplitude_bounds,
            "state": state.value,
            "amplitude_settled": self.settled >= s.lock_updates,
            "lock_band_rad": s.lock_band_rad,
        }
        session.log_record(loop=record)
        self.frequency, self.vpp, self.previous = frequency, vpp, (x, z)
        return record

    def _locked_note(self, record: dict[str, Any], started: int) -> str:
        took = record["t_s"] - started / self.session.rate
        return (
            f"loop at {math.degrees(self.rate):g} deg/s locked after {took:.1f} s at "
            f"{record['natural_frequency_hz']:.6f} Hz"
        )

    def _finish(self, locked: bool, started: int) -> None:
        session, s = self.session, self.s
        held = self.held
        span = (held[0]["index"] - held[0]["window"], held[-1]["index"]) if locked else (0, 0)
        if locked:
            session.mark("tracking", *span, rate=self.rate, mode=s.mode)
        frequency = float(np.mean([r["natural_frequency_hz"] for r in held])) if held else math.nan
        session.log_record(
            tracked={
                "rate": self.rate,
                "locked": locked,
                "frequency_hz": frequency,
                "started": started,
                "ended": session.index,
                "hold": list(span),
                "losses": self.losses,
            }
        )
        if locked:
            return
        last = math.degrees(self.errors[-1]) if self.errors else math.nan
        what = "no lock" if self.state is not LockState.LOCKED else "locked, but the amplitude"
        if self.state is LockState.LOCKED:
            what += f" not within +-{100 * s.amplitude_band:g} % of its set point"
        problem = (
            f"{what} within {s.lock_timeout_s:g} s (phase error {last:.2f} deg, band "
            f"+-{math.degrees(s.lock_band_rad):.3g} deg; last command {self.frequency:.6f} Hz, "
            f"{self.vpp:.4g} Vpp)"
        )
        if not s.require_lock:
            session.note(f"loop at {math.degrees(self.rate):g} deg/s: {problem}; going on")
            return
        raise InterlockError(
            "loop",
            f"resonance lock at {math.degrees(self.rate):g} deg/s",
            problem,
            "check that damping_ratio is the ring's (a ring-down measures it), that the "
            "start frequency is near the mode (drive_frequency=measured), and the loop's "
            "frequency and amplitude bounds; the run file holds every update",
        )


def _clip(value: float, bounds: tuple[float, float]) -> float:
    return min(max(value, bounds[0]), bounds[1])
