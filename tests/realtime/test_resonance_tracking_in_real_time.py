"""resonance-tracking at speed 1: the loop in wall time, through all four real drivers.

``-m realtime`` (about 80 s). In real time the DAQ hands the pump 0.1 s blocks and the
DS345's commands cross a pseudo-terminal while the world runs on, so each command acts
later after its window than on virtual time (the delay the loop's model allows for).
The targets are the issue's, against the world's truth: lock within 60 s starting
0.1 Hz off, the tracked frequency within 5 mHz of a natural frequency, the amplitude
within 2 % of its set point, with the shaker's noise at noise-sigma's level.
"""

import math

import pytest

from labgyro.rig import build_rig
from protocols.base import run_protocol
from protocols.registry import get_protocol
from tests.protocols.conftest import simulated_config
from tests.protocols.test_safety import assert_safe

pytestmark = pytest.mark.realtime


def test_the_loop_locks_and_tracks_in_real_time(tmp_path):
    with build_rig(simulated_config(speed=1)) as rig:
        world = rig.world
        given = {
            "rates": "0,90",
            "drive_frequency": world.truth(0.0).natural_frequencies_hz[0] + 0.1,
            "shaker_level": "1",
            "hold_updates": "10",
        }
        outcome = run_protocol(get_protocol("resonance-tracking"), rig, given, directory=tmp_path)
        truth = {r: world.truth(math.radians(r)).natural_frequencies_hz for r in (0.0, 90.0)}
        card = rig.links["daq"]
        assert_safe(rig)
    assert outcome.status.value == "complete", outcome.reason
    assert (outcome.acquisition.gaps, outcome.acquisition.overflows, card.overflows) == (0, 0, 0)
    for row in outcome.result.summary["rates"]:
        print(f"\n{row}")
        assert row["locked"] and row["lock_time_s"] <= 60.0
        nearest = min(abs(row["tracked_frequency_hz"] - f) for f in truth[row["rate_deg_s"]])
        assert nearest < 5e-3
        assert abs(row["amplitude_relative_error"]) < 0.02
