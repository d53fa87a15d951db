"""Every protocol, aborted at several points or refused by its dry run, leaves the rig safe.

Aborted: the simulated table received STO and is stopping, the generator is at its
minimum with modulation off, the shaker is off, and the run file says ``aborted`` and
holds every sample acquired (counted against the blocks the protocol received).
Refused: nothing was sent to any instrument and no run file exists.
"""

import math

import pytest

from labgyro.errors import InputError
from labgyro.storage.reader import RunReader
from labgyro.storage.schema import RunStatus
from protocols.base import PlanError, dry_run, run_protocol
from protocols.registry import PROTOCOLS
from protocols.session import RunControl

from .conftest import simulated_config

#: Small parameters that keep each protocol's run short (rig time).
QUICK = {
    "frequency-sweep": {"rates": "0,90", "sweep_time": "20", "tail": "2", "settle": "1"},
    "stability-study": {"zetas": "0.03", "path_steps": "3000", "path_time": "0.2ms"},
    "noise-sigma": {"rates": "0,90", "settle": "3", "shaker_settle": "1"},
    "rate-output": {"rates": "-1,0,1", "settle": "1", "step_time": "2", "stationary": "10"},
    "rate-linearity": {"rates": "0,50,100", "settle": "1", "record": "1"},
    "resonance-tracking": {
        "rates": "0",
        "lock_band": "10",
        "lock_updates": "2",
        "amplitude_band": "50",
        "hold_updates": "2",
        "settle": "0",
    },
    "mass-mismatch": {
        "locations": "3",
        "masses": "2.5",
        "start": "10.1",
        "stop": "10.3",
        "fine_step": "0",
        "settle": "1",
        "record": "1",
    },
}


def _quick(name):
    return dict(QUICK.get(name, {}))


def _blocks_then_abort(after):
    """A RunControl aborting once ``after`` blocks have arrived; counts the samples."""
    control = RunControl()
    control.samples = 0
    control.blocks = 0

    def on_block(block):
        control.samples += block.n_samples
        control.blocks += 1
        if control.blocks >= after:
            control.abort("test abort")

    control.on_block = on_block
    return control


def assert_safe(rig):
    world = rig.world
    table = world.table
    final = table._plan[-1]
    assert final.rate == 0.0 and final.acceleration == 0.0, "the table is not stopping"
    assert world.generator.sweep is None
    assert world.generator.amplitude == world.generator.limits.min_amplitude
    assert world.shaker.state().mode.value == "off"
    assert not rig.daq.acquiring


@pytest.mark.parametrize("name", sorted(PROTOCOLS))
@pytest.mark.parametrize("after", [1, 7, 60])
def test_abort_leaves_the_rig_safe_and_the_data_kept(rig, tmp_path, name, after):
    control = _blocks_then_abort(after)
    outcome = run_protocol(PROTOCOLS[name], rig, _quick(name), directory=tmp_path, control=control)
    if control.blocks < after:  # the protocol finished before the abort point
        assert outcome.status is RunStatus.COMPLETE
        return
    assert outcome.status is RunStatus.ABORTED
    assert "test abort" in outcome.reason
    assert_safe(rig)
    with RunReader(outcome.run_file) as reader:
        assert reader.status is RunStatus.ABORTED
        assert reader.n_samples == control.samples
        table_commands = [e.command for e in reader.events() if e.instrument.startswith("Aero")]
        if table_commands:
            assert table_commands[-1] == "STO\r"


@pytest.mark.parametrize("name", sorted(PROTOCOLS))
def test_abort_at_an_operator_prompt(tmp_path, name):
    from labgyro.rig import build_rig

    control = RunControl()

    class AbortingOperator:
        def ask(self, prompt):
            control.abort("aborted at a prompt")
            return True

    with build_rig(simulated_config(), operator=AbortingOperator()) as rig:
        outcome = run_protocol(
            PROTOCOLS[name], rig, _quick(name), directory=tmp_path, control=control
        )
        if not control.aborted:  # the protocol asks nothing
            assert outcome.status is RunStatus.COMPLETE
            return
        assert outcome.status is RunStatus.ABORTED
        assert_safe(rig)


@pytest.mark.parametrize("name", sorted(PROTOCOLS))
def test_every_default_plan_passes_the_dry_run(name):
    plan = dry_run(PROTOCOLS[name], simulated_config(), _quick(name))
    assert plan.steps and plan.duration_s >= 0.0


def test_a_plan_beyond_the_limits_is_refused_before_anything_moves(rig, tmp_path):
    text_config = simulated_config()
    with pytest.raises(PlanError) as refused:
        run_protocol(
            PROTOCOLS["frequency-sweep"],
            rig,
            {"rates": "0,450", "amplitude": "8"},
            directory=tmp_path,
        )
    message = str(refused.value)
    assert "table rate 450 deg/s exceeds the rig's limit 500" not in message
    assert "excitation amplitude 8 Vpp exceeds the rig's limit 5 Vpp" in message
    assert list(tmp_path.iterdir()) == []
    assert len(rig.table.transport.transcript) == 0
    assert len(rig.generator.transport.transcript) == 0
    assert text_config.limits.max_rate == pytest.approx(math.radians(500))


@pytest.mark.parametrize(
    ("given", "expected"),
    [
        ({"rates": "0,600"}, "parameter rates: 600deg/s is above the maximum 500deg/s"),
        ({"start": "20", "stop": "10"}, "sweep start 20 Hz must be below its stop 10 Hz"),
        ({"amplitude": "1 furlong"}, "unknown unit 'furlong'"),
        ({"speed": "3"}, "has no parameter 'speed'"),
        ({"response": "thermocouple"}, "no DAQ channel 'thermocouple'"),
    ],
)
def test_invalid_parameters_are_refused_with_a_clear_message(rig, tmp_path, given, expected):
    with pytest.raises(InputError, match=expected.replace("(", r"\(")):
        run_protocol(PROTOCOLS["frequency-sweep"], rig, given, directory=tmp_path)
    assert list(tmp_path.iterdir()) == []
    assert len(rig.table.transport.transcript) == 0


def test_a_plan_longer_than_the_rigs_run_time_limit_is_refused():
    config = simulated_config()
    with pytest.raises(PlanError, match=r"takes 8.54 h of rig time, beyond the rig's limit 8 h"):
        dry_run(
            PROTOCOLS["frequency-sweep"],
            config,
            {"rates": ",".join(["0"] * 30), "sweep_time": "1000"},
        )


def test_an_aborted_mass_mismatch_run_asks_for_the_mass_to_come_off(rig, tmp_path):
    control = RunControl()
    placed = []

    def abort_once_the_mass_is_on(block):
        if rig.world.ring.point_mass[0] > 0.0:
            placed.append(rig.world.ring.point_mass)
            control.abort("test abort with the mass on")

    control.on_block = abort_once_the_mass_is_on
    outcome = run_protocol(
        PROTOCOLS["mass-mismatch"],
        rig,
        _quick("mass-mismatch"),
        directory=tmp_path,
        control=control,
    )
    assert outcome.status is RunStatus.ABORTED and placed
    assert rig.world.ring.point_mass[0] == 0.0  # the simulated operator took it off
    with RunReader(outcome.run_file) as reader:
        titles = [e.command for e in reader.events() if e.instrument == "operator"]
        assert "Remove the mass" in titles[-1]
        assert reader.reason.startswith("test abort with the mass on")
