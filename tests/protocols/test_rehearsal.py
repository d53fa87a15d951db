"""The dry run sees every command: a plan is rehearsed on a recording rig before anything moves.

Plug-in steps that declare nothing (``problems()`` is the default, empty) are refused when
what they send breaks the rig's limits: by the parameter's name at the rig's command path,
or by the simulated world's state after the command, whatever the method is called.
"""

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

from drivers.interfaces import InterlockError
from drivers.srs_ds345 import AmplitudeUnit
from labgyro.rig import build_rig
from labgyro.storage.schema import RunStatus
from protocols.base import PlanError, Protocol, dry_run, run_protocol
from protocols.steps import PrepareTable, SafeState, Step
from tests.protocols.conftest import simulated_config


@dataclass(frozen=True)
class Spin(Step):
    """Jogs at ``deg_s`` and declares nothing."""

    deg_s: float

    @property
    def description(self) -> str:
        return "a lab's own spin"

    def perform(self, session) -> None:
        session.rig.table.jog(math.radians(self.deg_s))
        session.wait(1.0)


@dataclass(frozen=True)
class RawAmplitude(Step):
    """Sends the DS345 an AMPL of its own, through a method with no named quantity, which
    neither the rig's limits nor the driver's ranges see."""

    vpp: float

    @property
    def description(self) -> str:
        return "a lab's own raw AMPL"

    def perform(self, session) -> None:
        session.rig.generator.sine(10.4, 1.0)
        session.rig.generator._set(f"AMPL {self.vpp}VP")
        session.wait(1.0)


@dataclass(frozen=True)
class InRms(Step):
    """Sets the DS345's amplitude in V RMS."""

    vrms: float

    @property
    def description(self) -> str:
        return "a lab's own excitation in V RMS"

    def perform(self, session) -> None:
        session.rig.generator.sine(10.4, 1.0)
        session.rig.generator.set_amplitude_in(self.vrms, AmplitudeUnit.VRMS)
        session.wait(1.0)


@dataclass(frozen=True)
class ComputedButCommands(Step):
    """Claims to command nothing (not rehearsed) but jogs."""

    rehearsed = False

    @property
    def description(self) -> str:
        return "a computation that jogs"

    def perform(self, session) -> None:
        session.rig.table.jog(math.radians(10.0))


class Plugged(Protocol):
    """A lab's protocol made of the given steps."""

    name = "plugged"
    title = "a plug-in protocol"
    description = "steps of a lab's own"
    parameters = ()

    def __init__(self, *steps: Step) -> None:
        self.steps = steps

    def plan(self, values):
        return [PrepareTable(), *self.steps, SafeState()]


def test_a_plug_in_step_that_declares_nothing_and_jogs_at_600_deg_s_is_refused(tmp_path: Path):
    protocol = Plugged(Spin(600.0))
    with build_rig(simulated_config()) as rig:
        with pytest.raises(PlanError) as refused:
            run_protocol(protocol, rig, {}, directory=tmp_path)
        times = np.array([rig.world.time, rig.world.time + 1e6])
        _, rate, _ = rig.world.table.motion(times)
        assert not rig.world.table.servo and np.all(rate == 0.0)  # nothing moved
    message = str(refused.value)
    assert "step 2 (a lab's own spin, jog(rate=10.472))" in message
    assert "table rate 600 deg/s exceeds the rig's limit 500 deg/s (limits.max_rate)" in message
    assert not list(tmp_path.glob("*.h5"))  # no file was made


def test_a_command_no_check_names_is_caught_by_the_simulated_world():
    with pytest.raises(PlanError) as refused:
        dry_run(Plugged(RawAmplitude(8.0)), simulated_config(), {})
    message = str(refused.value)
    assert "step 2 (a lab's own raw AMPL): after generator._set(command='AMPL 8.0VP')" in message
    assert "generator shows: excitation amplitude 8 Vpp exceeds the rig's limit 5 Vpp" in message


def test_an_amplitude_in_another_unit_is_refused_by_the_drivers_own_range():
    with pytest.raises(PlanError, match=r"step 2 .*AMPL 3VR.*amplitude 8\.485"):
        dry_run(Plugged(InRms(3.0)), simulated_config(), {})  # 3 V RMS = 8.49 Vpp


def test_within_the_limits_the_rehearsal_records_every_command_with_its_step():
    plan = dry_run(Plugged(Spin(100.0), InRms(0.5)), simulated_config(), {})
    commands = plan.rehearsal.commands
    by_step = {(entry.step, entry.command.section, entry.command.method) for entry in commands}
    assert (2, "table", "jog") in by_step
    assert (3, "generator", "set_amplitude_in") in by_step
    assert (1, "table", "set_max_rate") in by_step
    assert all(entry.command.outcome == "done" for entry in plan.rehearsal.commands)
    assert plan.rehearsal.ended_early == ""


def test_a_step_that_is_not_rehearsed_may_command_nothing_in_the_run(tmp_path: Path):
    protocol = Plugged(ComputedButCommands())
    plan = dry_run(protocol, simulated_config(), {})  # the rehearsal leaves it out
    assert all(entry.step != 2 for entry in plan.rehearsal.commands)
    with build_rig(simulated_config()) as rig:
        outcome = run_protocol(protocol, rig, {}, directory=tmp_path)
        _, rate, _ = rig.world.table.motion(np.array([rig.world.time + 1e6]))
    assert outcome.status is RunStatus.FAILED
    assert isinstance(outcome.error, InterlockError)
    assert "a computation that jogs commands no instrument" in outcome.reason
    assert rate[0] == 0.0
