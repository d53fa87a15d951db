"""The drive frequency's field offers the measured natural frequency, with its source.

The rig state is written here as plain JSON (what ``frequency-sweep`` leaves in the data
directory), so the form is checked against the file, not against the code that writes it.
"""

import json
from pathlib import Path

import pytest

from labgyro.gui.forms import ParameterForm
from labgyro.gui.protocol_panel import ProtocolPanel
from labgyro.rig_config import load_rig_config
from labgyro.rig_state import STATE_FILE, RigState
from protocols.base import dry_run
from protocols.registry import PROTOCOLS, get_protocol

#: Where the form's picture goes (looked at by hand).
PICTURE = Path("/work/briefs/out/h3-form.png")
SWEEP_FILE = "frequency-sweep-20261223T101500Z-000.h5"


def _write_state(directory, *entries):
    """A rig-state file holding ``entries`` of (value Hz, run file name, UTC time)."""
    document = {
        "format": "labgyro-rig-state",
        "version": 1,
        "entries": [
            {
                "name": "natural_frequency",
                "value": value,
                "unit": "Hz",
                "run_file": str(directory / run_file),
                "protocol": "frequency-sweep",
                "time": time,
            }
            for value, run_file, time in entries
        ],
    }
    (directory / STATE_FILE).write_text(json.dumps(document))


@pytest.fixture
def state(tmp_path):
    _write_state(
        tmp_path,
        (10.2, "frequency-sweep-20261222T090000Z-000.h5", "2026-12-22T09:05:00Z"),
        (10.398123, SWEEP_FILE, "2026-12-23T10:17:42Z"),
    )
    return RigState(tmp_path / STATE_FILE)


def test_the_field_shows_the_latest_measured_value_and_where_it_came_from(qtbot, state):
    form = ParameterForm(get_protocol("rate-output"), state=state)
    qtbot.addWidget(form)
    field = form.fields["drive_frequency"]
    assert field.text() == "10.3981" and field.valid
    assert field.unit.text() == "Hz, measured"
    tip = field.toolTip()
    assert SWEEP_FILE in tip and "2026-12-23T10:17:42Z" in tip and "frequency-sweep" in tip
    assert form.labels["drive_frequency"].toolTip() == tip
    plan = dry_run(form.protocol, load_rig_config(None), form.changed(), rehearse=False)
    assert plan.values["drive_frequency"] == pytest.approx(10.3981)
    form.show()
    PICTURE.parent.mkdir(parents=True, exist_ok=True)
    assert form.grab().save(str(PICTURE))


@pytest.mark.parametrize("name", ["noise-sigma", "rate-linearity"])
def test_every_consumer_of_the_natural_frequency_is_offered_it(qtbot, state, name):
    form = ParameterForm(get_protocol(name), state=state)
    qtbot.addWidget(form)
    assert form.fields["drive_frequency"].text() == "10.3981"


def test_without_a_record_the_default_stays_and_says_nothing(qtbot, tmp_path):
    form = ParameterForm(get_protocol("rate-output"), state=RigState(tmp_path / STATE_FILE))
    qtbot.addWidget(form)
    field = form.fields["drive_frequency"]
    assert (field.text(), field.unit.text()) == ("10.4", "Hz")
    assert "measured" not in field.toolTip()
    assert "drive_frequency" not in form.changed()


def test_a_corrupt_record_leaves_the_default_and_says_why(qtbot, tmp_path):
    (tmp_path / STATE_FILE).write_text("not json")
    form = ParameterForm(get_protocol("rate-output"), state=RigState(tmp_path / STATE_FILE))
    qtbot.addWidget(form)
    field = form.fields["drive_frequency"]
    assert field.text() == "10.4"
    assert "no measured value offered" in field.toolTip()
    assert str(tmp_path / STATE_FILE) in field.toolTip()


def test_a_value_typed_is_kept_when_a_new_measurement_arrives(qtbot, state, tmp_path):
    form = ParameterForm(get_protocol("rate-output"), state=state)
    qtbot.addWidget(form)
    field = form.fields["drive_frequency"]
    field.set_text("10.5")
    assert field.unit.text() == "Hz"
    assert "replaced by the value typed" in field.toolTip()
    _write_state(tmp_path, (10.41, "frequency-sweep-20261223T120000Z-000.h5", "2026-12-23T12:01Z"))
    form.offer_measured()
    assert field.text() == "10.5"


def test_the_panel_reads_the_record_again_when_a_protocol_is_chosen(qtbot, tmp_path):
    panel = ProtocolPanel(
        PROTOCOLS,
        load_rig_config(None),
        on_run=lambda *a: False,
        on_abort=lambda: None,
        directory=tmp_path,
    )
    qtbot.addWidget(panel)
    form = panel.select("rate-output")
    assert form.fields["drive_frequency"].text() == "10.4"
    later = "frequency-sweep-20261223T140000Z-000.h5"
    _write_state(tmp_path, (10.3877, later, "2026-12-23T14:02:10Z"))
    panel.select("frequency-sweep")
    form = panel.select("rate-output")
    assert form.fields["drive_frequency"].text() == "10.3877"
    assert later in form.fields["drive_frequency"].toolTip()
