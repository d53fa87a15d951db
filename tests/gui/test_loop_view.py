"""The loop's live view: what it draws is what the run file records, update by update."""

import math

import numpy as np

from labgyro.gui.loop_updates import LoopUpdate, forward
from labgyro.gui.loop_view import LoopView
from labgyro.storage.reader import RunReader
from labgyro.storage.schema import RunStatus
from protocols.segments import protocol_records

from .conftest import wait_for_outcome

QUICK = {"rates": "0", "lock_band": "10", "lock_updates": "2", "hold_updates": "3"}


def update(t, state="acquiring", error=0.01):
    return {
        "t_s": t,
        "rate": math.radians(90.0),
        "frequency_hz": 10.2 + 0.001 * t,
        "natural_frequency_hz": 10.2014,
        "phase_error_rad": error,
        "amplitude_relative_error": -0.01,
        "command_frequency_hz": 10.21,
        "command_amplitude_vpp": 0.18,
        "state": state,
        "lock_band_rad": math.radians(1.0),
    }


def test_only_loop_records_are_forwarded():
    put = []
    forward({"note": "hello"}, put.append)
    forward({"loop": update(1.0)}, put.append)
    assert put == [LoopUpdate(update(1.0))]


def test_the_view_draws_each_update_and_a_new_run_clears_it(qtbot):
    view = LoopView()
    qtbot.addWidget(view)
    for t in (1.0, 2.0, 3.0):
        view.add(update(t, "locked" if t > 2 else "acquiring"))
    np.testing.assert_allclose(view.series("t_s"), [1.0, 2.0, 3.0])
    x, y = view.curves["locked"].getData()
    np.testing.assert_allclose(x, [3.0])
    np.testing.assert_allclose(y, [math.degrees(0.01)])
    assert "LOCKED" in view.state.text() and "90 deg/s" in view.state.text()
    view.add(update(0.5))  # earlier: another run
    np.testing.assert_allclose(view.series("t_s"), [0.5])


def test_a_run_from_the_window_shows_every_update_the_run_file_holds(qtbot, window):
    form = window.protocol_panel.select("resonance-tracking")
    form.set_values(QUICK)
    window.protocol_panel.run_button.click()
    outcome = wait_for_outcome(qtbot, window)
    assert outcome.status is RunStatus.COMPLETE, outcome.reason
    with RunReader(outcome.run_file) as reader:
        stored = [record["loop"] for record in protocol_records(reader, "loop")]
    qtbot.waitUntil(lambda: len(window.loop_view.updates) == len(stored), timeout=10_000)
    assert list(window.loop_view.updates) == stored
    _, y = window.loop_view.curves["drive"].getData()
    np.testing.assert_allclose(y, [u["frequency_hz"] for u in stored])
