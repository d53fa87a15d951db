"""The dry run's rehearsal: the plan performed on a recording rig, every command checked.

A step's declared :meth:`~protocols.steps.Step.problems` are early, readable messages,
but a step may forget to declare a set point, or choose one from its data. So the dry
run also *performs* the plan, before anything real moves, on a recording rig: the
simulated rig of the same configuration (the configured instrument kinds, their real
drivers on the byte simulators and the simulated nidaqmx library), in virtual time, with
no run file. Every command passes the rig's command path, which refuses anything beyond
the rig's limits (:class:`~labgyro.instruments.base.Limited`), and after each one the
simulated world itself is checked against the limits (what the instruments were made to
do, whatever the method was called). The first refusal ends the rehearsal as a
:class:`RehearsalRefused` naming the step and the command; the commands recorded are
kept for the dry run's listing.

A step that fails on the recording rig for any other reason (a check that the simulated
world does not pass, an instrument's error) ends the rehearsal without refusing the
plan: the simulated rig is not the rig, and the run checks every command against the
limits again as it sends it. :class:`Rehearsal` says how far it got.

A step that commands no instrument and costs real work (a computed stability study)
says so with ``rehearsed = False``; it is left out here, and the rig refuses any command
from it during the run, so the declaration cannot hide a command.
"""

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from drivers.interfaces import InstrumentError, LimitError
from labgyro.errors import InputError
from labgyro.instruments import roles
from labgyro.ledger import Command
from labgyro.rig import Rig, build_rig
from labgyro.rig_config import Limits, RigConfig
from protocols.session import RunControl, Session
from protocols.steps import Step

#: Samples per DAQ block of the recording rig: the rehearsal reads in long blocks.
REHEARSAL_BLOCK = 1000


@dataclass(frozen=True)
class Rehearsed:
    """A command sent in the rehearsal: ``step`` (1-based), its description, the command."""

    step: int
    description: str
    command: Command


@dataclass(frozen=True)
class Rehearsal:
    """What the rehearsal did: the commands sent, and why it ended early ("" if it did not)."""

    commands: tuple[Rehearsed, ...] = ()
    ended_early: str = ""


def bounds(rehearsal: Rehearsal, limits: Limits) -> list[str]:
    """The range of every limited quantity the rehearsal commanded, against its limit:
    ``table rate 0 to 180 deg/s (limit 500 deg/s)``, one line per quantity."""
    known = roles()
    seen: dict[tuple[str, str], list[float]] = {}
    for entry in rehearsal.commands:
        command = entry.command
        if command.outcome.startswith("refused") or command.section not in known:
            continue
        for quantity in known[command.section].limited:
            value = command.arguments.get(quantity.parameter)
            if isinstance(value, int | float) and not isinstance(value, bool):
                seen.setdefault((command.section, quantity.parameter), []).append(abs(value))
    lines = []
    for section, role in known.items():
        for quantity in role.limited:
            values = seen.get((section, quantity.parameter))
            if not values:
                continue
            shown = math.degrees if quantity.degrees else float
            low, high, limit = shown(min(values)), shown(max(values)), shown(
                getattr(limits, quantity.key)
            )
            spread = f"{high:g}" if low == high else f"{low:g} to {high:g}"
            lines.append(
                f"{role.label}: {quantity.what} {spread} {quantity.unit} (limit {limit:g} "
                f"{quantity.unit})"
            )
    return lines


class RehearsalRefused(InputError):
    """The rehearsal found a command the rig refuses; ``problem`` names the step and the command."""

    def __init__(self, problem: str) -> None:
        self.problem = problem
        super().__init__(problem)


def rehearsal_config(config: RigConfig) -> RigConfig:
    """``config`` as a recording rig: every instrument simulated, virtual time, long blocks."""

    def simulated(section: Any) -> Any:
        if dataclasses.is_dataclass(section) and hasattr(section, "backend"):
            return dataclasses.replace(section, backend="simulated")
        return section

    daq = simulated(config.daq)
    block = max(daq.samples_per_block, min(REHEARSAL_BLOCK, daq.buffer_samples // 2))
    return dataclasses.replace(
        config,
        table=simulated(config.table),
        generator=simulated(config.generator),
        shaker=simulated(config.shaker),
        daq=dataclasses.replace(daq, samples_per_block=block),
        others={section: simulated(other) for section, other in config.others.items()},
        simulation=dataclasses.replace(config.simulation, speed=0.0, operator_response_time=0.0),
    )


def rehearse(steps: Sequence[Step], config: RigConfig, planned_s: float) -> Rehearsal:
    """Perform ``steps`` on the recording rig of ``config``; what they sent.

    Raises RehearsalRefused at the first command the rig's limits (or the driver's own
    ranges) refuse, or that leaves the simulated world beyond the limits, naming the step.
    """
    performed = [(number, step) for number, step in enumerate(steps, 1) if step.rehearsed]
    if not performed:
        return Rehearsal()
    recorded: list[Rehearsed] = []
    current: list[tuple[int, Step]] = [performed[0]]
    ended_early = ""
    with build_rig(rehearsal_config(config)) as rig:
        world_limits = _WorldCheck(rig, config.limits)

        def settled(command: Command) -> None:
            number, step = current[0]
            recorded.append(Rehearsed(number, step.description, command))
            if not command.outcome.startswith("refused"):
                world_limits.check(number, step, command)

        rig.ledger.on_settled.append(settled)
        session = Session(rig, None, RunControl(), planned_s)
        session.start()
        try:
            for number, step in performed:
                current[0] = (number, step)
                with rig.acting_as(f"rehearsal, step {number}"):
                    ended_early = _perform(number, step, session, world_limits)
                if ended_early:
                    break
        finally:
            session.stop()
    return Rehearsal(tuple(recorded), ended_early)


def _perform(number: int, step: Step, session: Session, check: "_WorldCheck") -> str:
    """Perform one step; why the rehearsal ends here ("" if it goes on)."""
    try:
        step.perform(session)
    except LimitError as refused:
        raise RehearsalRefused(
            f"step {number} ({step.description}, {refused.command}): {refused.problem}"
        ) from refused
    except (InstrumentError, InputError, ArithmeticError, ValueError) as failure:
        check.raise_found()
        return (
            f"rehearsed up to step {number} ({step.description}), which failed on the "
            f"simulated rig: {failure}"
        )
    check.raise_found()
    return ""


class _WorldCheck:
    """The simulated world after each command, against the rig's limits."""

    def __init__(self, rig: Rig, limits: Limits) -> None:
        self.world, self.limits = rig.world, limits
        self.found: str | None = None
        known = roles()
        self.quantities = {
            (section, quantity.parameter): quantity
            for section in ("table", "generator", "shaker")
            for quantity in known[section].limited
        }

    def check(self, number: int, step: Step, command: Command) -> None:
        if self.found is not None:
            return
        for parameter, value in self._state(command.section).items():
            problem = self.quantities[(command.section, parameter)].problem(value, self.limits)
            if problem is not None:
                self.found = (
                    f"step {number} ({step.description}): after {command.section}."
                    f"{command.text} the simulated {command.section} shows: {problem}"
                )
                return

    def raise_found(self) -> None:
        if self.found is not None:
            raise RehearsalRefused(self.found)

    def _state(self, section: str) -> dict[str, float]:
        """What the world's ``section`` does now: the table's rate once its motion has run,
        the generator's frequencies while its output is above the floor."""
        world = self.world
        state: dict[str, float] = {}
        if section == "table":
            times = np.array([world.time, world.time + 1e6])
            state["rate"] = float(np.max(np.abs(world.table.motion(times)[1])))
        elif section == "generator":
            generator = world.generator
            state["amplitude_vpp"] = generator.amplitude
            if generator.amplitude > generator.limits.min_amplitude:
                state["frequency"] = generator.frequency
                if generator.sweep is not None:
                    state["start"], state["stop"] = generator.sweep.start, generator.sweep.stop
        elif section == "shaker":
            state["level"] = world.shaker.state().level
        return {key: value for key, value in state.items() if math.isfinite(value)}
