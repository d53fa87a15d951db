"""The steps a protocol's plan is made of: each checks itself against the rig's limits,
estimates its duration, and performs itself on a :class:`~protocols.session.Session`.

A protocol's plan is a list of steps computed from its parameters alone, so the dry run
(:func:`protocols.base.dry_run`) sees every set point and every duration before anything
moves, and the run performs exactly that list.
"""

import abc
import math
from dataclasses import dataclass, field, replace
from typing import Any, ClassVar

from labgyro.instruments.base import ROLES, Limited
from labgyro.operator import Prompt
from labgyro.rig_config import Limits
from protocols.session import Session

#: A jog counts as reached when |rate - set point| is below this, rad/s (0.1 deg/s).
RATE_TOLERANCE = math.radians(0.1)
#: Longest single sweep, s: the DS345's slowest sweep rate is 1 mHz.
MAX_SWEEP_S = 1000.0


class Step(abc.ABC):
    """One step of a plan.

    ``rehearsed``: whether the dry run performs it on its recording rig (the default). A
    step that commands no instrument and costs real work (a computed study) sets it
    False; the rig then refuses any command from it during the run.
    """

    rehearsed: ClassVar[bool] = True

    @property
    @abc.abstractmethod
    def description(self) -> str:
        """What the step does, for the dry run's listing and the run's log."""

    def problems(self, limits: Limits) -> list[str]:
        """Why the step cannot run within ``limits`` (empty when it can)."""
        return []

    def duration(self, limits: Limits) -> float:
        """Estimated rig time the step takes, s."""
        return 0.0

    @abc.abstractmethod
    def perform(self, session: Session) -> None:
        """Do it."""


def _limited(section: str, parameter: str) -> Limited:
    return next(q for q in ROLES[section].limited if q.parameter == parameter)


def _rate_problem(rate: float, limits: Limits, what: str) -> list[str]:
    problem = replace(_limited("table", "rate"), what=what).problem(rate, limits)
    return [problem] if problem is not None else []


def excitation_problems(frequencies: tuple[float, ...], vpp: float, limits: Limits) -> list[str]:
    frequency = _limited("generator", "frequency")
    found = [frequency.problem(f, limits) for f in frequencies]
    found.append(_limited("generator", "amplitude_vpp").problem(vpp, limits))
    return [problem for problem in found if problem is not None]


@dataclass(frozen=True)
class PrepareTable(Step):
    """Servo on, MXV at the rig's rate limit, ACL at its acceleration limit."""

    @property
    def description(self) -> str:
        return "table: servo on, maximum rate and acceleration set to the rig's limits"

    def perform(self, session: Session) -> None:
        table, limits = session.rig.table, session.rig.limits
        table.servo_on()
        table.set_max_rate(limits.max_rate)
        table.set_acceleration(limits.max_acceleration)


@dataclass(frozen=True)
class Jog(Step):
    """Rotate at ``rate`` rad/s, wait until the table reports it, then settle ``settle`` s.

    ``previous`` is the rate before (rad/s), for the duration estimate.
    """

    rate: float
    settle: float = 0.0
    previous: float = 0.0

    @property
    def description(self) -> str:
        return f"table: jog at {math.degrees(self.rate):g} deg/s, then settle {self.settle:g} s"

    def problems(self, limits: Limits) -> list[str]:
        return _rate_problem(self.rate, limits, "table rate")

    def duration(self, limits: Limits) -> float:
        return abs(self.rate - self.previous) / limits.max_acceleration + self.settle

    def perform(self, session: Session) -> None:
        table = session.rig.table
        session.note(self.description)
        table.jog(self.rate)
        ramp = abs(self.rate - self.previous) / session.rig.limits.max_acceleration
        session.wait_for(
            lambda: abs(table.rate() - self.rate) < RATE_TOLERANCE,
            timeout=2.0 * ramp + 10.0,
            what=f"table rate {math.degrees(self.rate):g} deg/s",
            remedy="check the table's servo, brake and its maximum rate (MXV)",
        )
        session.wait(self.settle)


@dataclass(frozen=True)
class StopTable(Step):
    """STO, and wait until the table reports standstill."""

    previous: float = 0.0

    @property
    def description(self) -> str:
        return "table: stop"

    def duration(self, limits: Limits) -> float:
        return abs(self.previous) / limits.max_acceleration

    def perform(self, session: Session) -> None:
        table = session.rig.table
        session.note(self.description)
        table.stop()
        session.wait_for(
            lambda: abs(table.rate()) < RATE_TOLERANCE,
            timeout=2.0 * self.duration(session.rig.limits) + 10.0,
            what="table standstill",
            remedy="use the emergency brake knob on the controller",
        )


@dataclass(frozen=True)
class Sine(Step):
    """The generator outputs a sine of ``frequency`` Hz, ``amplitude_vpp`` V peak-to-peak."""

    frequency: float
    amplitude_vpp: float

    @property
    def description(self) -> str:
        return f"generator: sine {self.frequency:g} Hz, {self.amplitude_vpp:g} Vpp"

    def problems(self, limits: Limits) -> list[str]:
        return excitation_problems((self.frequency,), self.amplitude_vpp, limits)

    def perform(self, session: Session) -> None:
        session.note(self.description)
        session.rig.generator.sine(self.frequency, self.amplitude_vpp)


@dataclass(frozen=True)
class Shake(Step):
    """The shaker shakes with white noise of RMS ``level`` V (0: off)."""

    level: float

    @property
    def description(self) -> str:
        return f"shaker: white noise {self.level:g} V RMS" if self.level else "shaker: off"

    def problems(self, limits: Limits) -> list[str]:
        problem = _limited("shaker", "level").problem(self.level, limits)
        return [problem] if problem is not None else []

    def perform(self, session: Session) -> None:
        session.note(self.description)
        if self.level:
            session.rig.shaker.white_noise(self.level)
        else:
            session.rig.shaker.off()


@dataclass(frozen=True)
class Wait(Step):
    """Let ``seconds`` of rig time pass (recorded)."""

    seconds: float
    why: str = "settle"

    @property
    def description(self) -> str:
        return f"wait {self.seconds:g} s ({self.why})"

    def duration(self, limits: Limits) -> float:
        return self.seconds

    def perform(self, session: Session) -> None:
        session.note(self.description)
        session.wait(self.seconds)


@dataclass(frozen=True)
class Record(Step):
    """Record ``seconds`` as segment ``label`` with ``tags`` (its set points, SI)."""

    seconds: float
    label: str
    tags: dict[str, Any] = field(default_factory=dict)

    @property
    def description(self) -> str:
        tags = ", ".join(f"{key}={value:.6g}" for key, value in self.tags.items())
        return f"record {self.seconds:g} s as {self.label!r}" + (f" ({tags})" if tags else "")

    def duration(self, limits: Limits) -> float:
        return self.seconds

    def perform(self, session: Session) -> None:
        session.note(self.description)
        session.record(self.seconds, self.label, **self.tags)


@dataclass(frozen=True)
class SweepRecord(Step):
    """A single linear sweep ``start`` to ``stop`` Hz over ``seconds``, recorded with a tail.

    The generator first holds a sine at ``start`` for ``lead`` s (the ring reaches its
    steady state), the sweep is triggered at the start of the segment; at its end the
    generator goes to minimum output and the segment runs on ``tail`` s, so the response
    rings down inside it (what a DS345 outputs after a single sweep is not documented).
    """

    start: float
    stop: float
    seconds: float
    amplitude_vpp: float
    label: str
    lead: float = 5.0
    tail: float = 5.0
    tags: dict[str, Any] = field(default_factory=dict)

    @property
    def description(self) -> str:
        return (
            f"generator: linear sweep {self.start:g} to {self.stop:g} Hz in {self.seconds:g} s "
            f"at {self.amplitude_vpp:g} Vpp, recorded as {self.label!r}"
        )

    def problems(self, limits: Limits) -> list[str]:
        found = excitation_problems((self.start, self.stop), self.amplitude_vpp, limits)
        if not 0.0 < self.seconds <= MAX_SWEEP_S:
            found.append(
                f"sweep duration {self.seconds!r} s must be > 0 and at most {MAX_SWEEP_S:g} s "
                "(the DS345's slowest sweep rate, 1 mHz)"
            )
        return found

    def duration(self, limits: Limits) -> float:
        return self.lead + self.seconds + self.tail

    def perform(self, session: Session) -> None:
        generator = session.rig.generator
        session.note(self.description)
        generator.sine(self.start, self.amplitude_vpp)
        period = 1.0 / generator.linear_sweep(self.start, self.stop, 1.0 / self.seconds)
        session.wait(self.lead)
        generator.trigger()
        first = session.index
        session.wait(period)
        generator.safe_state()
        session.wait(self.tail)
        tags = {"start_hz": self.start, "stop_hz": self.stop, "sweep_s": period}
        session.mark(self.label, first, session.index, **tags, **self.tags)


@dataclass(frozen=True)
class Ask(Step):
    """A step done by hand: the operator is prompted (the simulated rig acts for them)."""

    prompt: Prompt

    @property
    def description(self) -> str:
        return f"operator: {self.prompt.title}: {self.prompt.instruction}"

    def perform(self, session: Session) -> None:
        session.ask(self.prompt)


@dataclass(frozen=True)
class SafeState(Step):
    """Every instrument to its safe state (the run also ends with it, whatever happens)."""

    @property
    def description(self) -> str:
        return "rig: safe state (table stopped, generator at minimum, shaker off)"

    def perform(self, session: Session) -> None:
        session.note(self.description)
        rig = session.rig
        rig.table.stop()
        rig.generator.safe_state()
        rig.shaker.off()
