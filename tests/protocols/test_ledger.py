"""The rig's ledger: what each instrument was told, by whom, checked against the wire.

The ledger's commanded state is what the GUI shows; these tests hold it to the bytes the
simulators received and to the world's motion, not to what the caller meant to do.
"""

import math
import threading
import time

import numpy as np
import pytest

from labgyro.instruments.commanded import describe_generator, describe_table, table_at_rest
from labgyro.polling import Poller
from labgyro.rig import build_rig
from protocols.base import run_protocol
from protocols.registry import get_protocol
from protocols.session import RunControl
from tests.protocols.conftest import simulated_config


class Received:
    """The commands the simulated generator receives, in order."""

    def __init__(self, rig) -> None:
        self.commands: list[str] = []
        simulator = rig.links["generator"].simulator
        respond = simulator.respond

        def logged(command: bytes) -> bytes:
            self.commands.append(command.decode("ascii").strip())
            return respond(command)

        simulator.respond = logged


def test_during_a_sweep_the_generators_state_is_the_sweep_the_wire_carried(tmp_path):
    seen: list[tuple[str, str, list[str]]] = []
    with build_rig(simulated_config()) as rig:
        wire = Received(rig)

        def on_block(block) -> None:
            view = rig.ledger.view("generator")
            sweep = view.commanded.get("modulation")
            if sweep and sweep["triggered"] is not None and not seen:
                seen.append((describe_generator(view), view.last.by, list(wire.commands)))

        control = RunControl(on_block=on_block)
        run_protocol(
            get_protocol("frequency-sweep"),
            rig,
            {"rates": "0", "sweep_time": "20s", "settle": "1s", "tail": "2s"},
            directory=tmp_path,
            control=control,
        )
        after = describe_generator(rig.ledger.view("generator"))
    (text, by, sent) = seen[0]
    assert text == "linear sweep 5-15 Hz at 0.05 Hz, 1 Vpp (triggered)"
    assert by == "run frequency-sweep"
    # the wire: the sine at 1 Vpp, then the sweep 5 to 15 Hz at 0.05 Hz, then the trigger
    start = sent.index("AMPL 1VP")
    assert sent.index("STFR 5") > start and sent.index("SPFR 15") > start
    assert sent.index("RATE 0.05") > start and sent.index("MENA 1") < sent.index("*TRG")
    assert after.startswith("safe state: sine")  # the run ended in the safe state
    assert "minimum amplitude" in after


def test_after_a_manual_sine_the_state_is_that_sine_by_its_caller():
    with build_rig(simulated_config()) as rig:
        wire = Received(rig)
        with rig.acting_as("GUI generator panel"):
            rig.generator.sine(50.0, 0.5)
        view = rig.ledger.view("generator")
    assert describe_generator(view) == "sine 50 Hz, 0.5 Vpp"
    assert view.last.by == "GUI generator panel" and view.last.outcome == "done"
    assert "FREQ 50" in wire.commands and "AMPL 0.5VP" in wire.commands


def test_after_stop_the_table_decelerates_until_a_reading_reports_rest():
    with build_rig(simulated_config()) as rig:
        lock, world = rig.links["rate_table"].lock, rig.world
        rig.table.servo_on()
        rig.table.jog(math.radians(360.0))
        with lock:
            world.advance(2.0)  # at 360 deg/s (the ramp takes 1 s at 360 deg/s^2)
        rig.table.rate()
        threading.Thread(target=rig.stop).start()  # STOP's own thread, as the GUI's
        while rig.ledger.view("table").commanded.get("motion", {}).get("kind") != "stop":
            pass
        rig.table.rate()  # the world has not moved on: still at speed
        decelerating = describe_table(rig.ledger.view("table"))
        with lock:
            world.advance(0.5)
        rig.table.rate()
        halfway = describe_table(rig.ledger.view("table"))
        with lock:
            world.advance(1.0)
        rig.table.rate()
        view = rig.ledger.view("table")
        _, rate, _ = world.table.motion(np.array([world.time]))
    assert "STO sent; decelerating from +360.0 deg/s" in decelerating
    assert "STO sent; decelerating from +180.0 deg/s" in halfway  # the newest reading
    assert rate[0] == 0.0 and table_at_rest(view)
    assert describe_table(view).startswith("servo on; stopped, at rest")
    assert view.last.by == "safe state (STOP)"


def test_the_poller_reads_the_table_when_nobody_else_does():
    with build_rig(simulated_config()) as rig:
        rig.table.servo_on()
        rig.table.jog(math.radians(90.0))
        with rig.links["rate_table"].lock:
            rig.world.advance(1.0)
        assert "rate" not in rig.ledger.view("table").readings  # nobody has read it yet
        with Poller(rig, interval_s=0.01):
            deadline = time.monotonic() + 10.0
            while "rate" not in rig.ledger.view("table").readings:
                assert time.monotonic() < deadline, "the poller never read the table"
                time.sleep(0.01)
        view = rig.ledger.view("table")
    assert math.degrees(view.readings["rate"].value) == pytest.approx(90.0, abs=1e-6)
    assert "position" in view.readings and "state" in rig.ledger.view("shaker").readings
    assert describe_table(view) == "servo on; jog +90.000 deg/s; reads +90.000 deg/s"
