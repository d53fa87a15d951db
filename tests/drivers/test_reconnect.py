"""A serial link lost and restored (a USB adapter unplugged and plugged back), on the simulators.

The simulated rig serves its rate table and generator behind stable paths (a pseudo-
terminal behind a symbolic link that goes while the link is down and comes back pointing
to a new terminal, as ``/dev/serial/by-id/...`` does) or on a TCP port that refuses
connections while down. The drivers reopen the port on their next command; what they send
first is read from the simulators' side of the wire (the rig's event log) and the world.
"""

import math

import numpy as np
import pytest

from drivers.interfaces import CommunicationError, SafeStateError
from labgyro.rig import build_rig
from labgyro.wrappers import unwrapped
from tests.bringup.conftest import simulated

DEG = math.pi / 180.0
ENERGISING_TABLE = ("SRV1", "JOG", "RMO", "MOV", "HOM", "VEL", "DIR")


@pytest.fixture(params=["pty", "tcp"])
def rig(request):
    config = simulated()
    from dataclasses import replace

    config = replace(config, simulation=replace(config.simulation, link=request.param))
    events: list = []
    built = build_rig(config)
    built.log_to(events.append)
    built.events = events
    yield built
    built.log_to(None)
    built.release()


def sent_on_the_reopened_port(rig, instrument: str) -> list[str]:
    """Commands that went to ``instrument`` (a name prefix) after its link was last lost.

    A port that vanished while idle fails on its next use: a write that fails is sent
    again on the reopened port (a pseudo-terminal), a write into a closed socket fails on
    its read and stays failed; either way the reopened port's first bytes follow.
    """
    lost = max(
        k for k, e in enumerate(rig.events) if e.command == "link lost" and instrument in e.reply
    )
    return [
        e.command.strip("\r\n")
        for e in rig.events[lost:]
        if e.instrument.startswith(instrument) and e.error is None
    ]


def next_use(call):
    """``call()``, once more if the link was found lost on a write into a closed socket."""
    try:
        return call()
    except CommunicationError as error:
        assert "socket disconnected" in str(error) or "reading from" in str(error)
        return call()


def rate_planned(rig) -> float:
    """The rate the world's table will have long from now, rad/s (0 once STO is taken)."""
    _, rate, _ = rig.world.table.motion(np.array([rig.world.time + 1e3]))
    return float(rate[0])


def drop_and_restore(rig, link: str, during=None):
    faults = rig.links[link].faults
    faults.drop()
    if during is not None:
        during()
    faults.restore()


def test_a_table_link_lost_mid_jog_latches_stop_and_sends_sto_first(rig):
    table = unwrapped(rig.table)
    table.servo_on()
    table.set_max_rate(100 * DEG)
    table.set_acceleration(200 * DEG)
    table.jog(30 * DEG)
    assert rate_planned(rig) == pytest.approx(30 * DEG)

    def unplugged():
        # The failed PVE sends STO, which cannot go out: the loudest error there is.
        with pytest.raises(SafeStateError, match="THE TABLE MAY STILL BE MOVING"):
            table.rate()
        assert rig.stop_latched  # the rig knows the table may be moving, unstoppable

    drop_and_restore(rig, "rate_table", unplugged)
    position = next_use(table.position)  # the next command reopens the port
    sent = sent_on_the_reopened_port(rig, "Aerosmith")
    assert sent == ["STO", "PVE", "PPO"]  # while latched: the stop and reads, no limits
    assert math.isfinite(position)
    assert rate_planned(rig) == 0.0  # the STO reached the table
    assert rig.stop_latched  # still latched: only the operator releases STOP
    assert table.settings_pending
    rig.release_stop()  # the limits held back go out now, and nothing that moves
    sent = sent_on_the_reopened_port(rig, "Aerosmith")
    assert sent[3:] == ["MXV100", "ACL200"]
    assert not [c for c in sent if c.startswith(ENERGISING_TABLE)]
    assert not table.settings_pending
    # Lost first; on TCP the port "opens" while the link is down (the connection is then
    # closed by the far end), so a try during the drop may count as one more loss.
    links = [e.command for e in rig.events if e.command.startswith("link ")]
    assert links[0] == "link lost" and links[-1] == "link reconnected"
    assert set(links) == {"link lost", "link reconnected"}


def test_a_table_link_lost_at_rest_reopens_without_sto_and_resends_the_limits(rig):
    table = unwrapped(rig.table)
    table.set_max_rate(250 * DEG)
    table.set_acceleration(90 * DEG)
    table.stop()
    drop_and_restore(rig, "rate_table")
    next_use(table.rate)
    sent = sent_on_the_reopened_port(rig, "Aerosmith")
    assert "STO" not in sent
    assert sent[:3] == ["PVE", "MXV250", "ACL90"]
    assert not rig.stop_latched


def test_a_generator_link_lost_comes_back_at_minimum_output(rig):
    generator = unwrapped(rig.generator)
    generator.sine(10.4, 2.0)
    assert rig.world.generator.amplitude == pytest.approx(2.0)
    drop_and_restore(rig, "generator")
    assert next_use(generator.frequency) == pytest.approx(10.4)
    sent = [c for c in sent_on_the_reopened_port(rig, "SRS") if c != "*ESR?"]
    assert sent == ["*IDN?", "MENA 0", "OFFS 0", "AMPL 0.01VP", "FUNC 0", "FREQ 10.4", "FREQ?"]
    assert rig.world.generator.amplitude == pytest.approx(0.01)
    assert not rig.stop_latched


def test_while_the_port_is_gone_each_command_says_so_and_the_next_one_after_restore_works(rig):
    table = unwrapped(rig.table)
    faults = rig.links["rate_table"].faults
    faults.drop()
    for _ in range(2):
        with pytest.raises(CommunicationError, match=r"link is down|failed"):
            table.rate()
    faults.restore()
    assert next_use(table.rate) == 0.0


def test_an_explicit_reconnect_restores_the_limits_at_once(rig):
    table = unwrapped(rig.table)
    table.set_max_rate(123 * DEG)
    drop_and_restore(rig, "rate_table")
    table.reconnect()
    assert sent_on_the_reopened_port(rig, "Aerosmith") == ["PVE", "MXV123"]


def test_a_run_during_which_a_link_is_lost_fails_with_its_data(tmp_path):
    from labgyro.storage.reader import RunReader
    from labgyro.storage.schema import RunStatus
    from protocols.base import run_protocol
    from protocols.registry import get_protocol
    from protocols.session import RunControl

    unplugged = []

    def unplug_briefly(fraction: float, _: str) -> None:
        if fraction > 0.3 and not unplugged:
            faults = rig.links["generator"].faults
            faults.drop()  # out and back in before the generator's next command
            faults.restore()
            unplugged.append(fraction)

    sweep = {"rates": "0,90", "sweep_time": "20", "tail": "2", "settle": "1"}
    with build_rig(simulated()) as rig:
        outcome = run_protocol(
            get_protocol("frequency-sweep"),
            rig,
            sweep,
            directory=tmp_path,
            control=RunControl(on_progress=unplug_briefly),
        )
        amplitude = rig.world.generator.amplitude
    assert unplugged, outcome.reason
    assert outcome.status is RunStatus.FAILED
    assert "the link was lost during the run" in outcome.reason
    assert amplitude == pytest.approx(0.01)  # safe at the end, over the reopened port
    with RunReader(outcome.run_file) as reader:
        assert reader.status is RunStatus.FAILED
        assert reader.n_samples > 0.3 * outcome.acquisition.samples
        assert any(e.command == "link lost" for e in reader.events())
