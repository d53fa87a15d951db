"""Each kind's safe state, as manuals/reliability.md lists it, checked on the wire.

The serial rows of the manual's table ("Safe states on the wire") are read from the
manual itself, so the manual and the instruments cannot drift apart: the bytes each
simulator receives during ``Rig.safe_state()`` must be exactly the row's. The shaker and
the DAQ, which have no wire, are checked in the simulated world and card.
"""

import re
from pathlib import Path

import pytest

from drivers.interfaces import ShakerMode
from labgyro.rig import build_rig
from labgyro.rig_config import load_rig_config

MANUAL = Path(__file__).parents[2] / "manuals" / "reliability.md"
RIGS = Path(__file__).parents[2] / "protocols" / "rigs"


def manual_rows() -> dict[str, list[str]]:
    """Kind -> the commands its row lists, in order (the backticked items)."""
    text = MANUAL.read_text()
    table = text[text.index("## Safe states on the wire") :]
    rows = {}
    for line in table.splitlines():
        found = re.match(r"^\| `([a-z0-9-]+)` \| (.*) \|$", line)
        if found:
            rows[found.group(1)] = re.findall(r"`([^`]+)`", found.group(2))
    return rows


def received_during_safe_state(rig, link: str) -> list[str]:
    simulator = rig.links[link].simulator
    received, respond = [], simulator.respond

    def logged(command: bytes) -> bytes:
        received.append(command.decode("ascii").strip())
        return respond(command)

    simulator.respond = logged
    rig.safe_state()
    simulator.respond = respond
    return received


@pytest.mark.parametrize(
    ("rig_file", "link", "model"),
    [
        ("simulated.toml", "rate_table", "aerosmith-1291br"),
        ("simulated.toml", "generator", "ds345"),
        ("keysight-33500.toml", "generator", "keysight-33500"),
    ],
)
def test_the_safe_state_sends_what_the_manual_says(rig_file, link, model):
    row = manual_rows()[model]
    with build_rig(load_rig_config(RIGS / rig_file)) as rig:
        rig.table.servo_on()
        rig.table.jog(1.0)  # something to stop
        rig.generator.sine(10.4, 1.0)  # something to bring down
        sent = received_during_safe_state(rig, link)
    expected = row[:1] if model == "aerosmith-1291br" else row  # STO acknowledged at once
    assert sent == expected


def test_the_manual_lists_every_built_in_kind():
    from labgyro.instruments import kinds

    assert set(manual_rows()) >= {kind.model for kind in kinds().values() if kind.new_role is None}


def test_the_shaker_and_daq_safe_states_leave_the_world_quiet():
    with build_rig(load_rig_config(RIGS / "simulated.toml")) as rig:
        rig.shaker.white_noise(0.5)
        assert rig.world.shaker.state().mode is ShakerMode.WHITE_NOISE
        rig.daq.start()
        rig.safe_state()
        assert rig.world.shaker.state().mode is ShakerMode.OFF
        assert not rig.daq.acquiring
