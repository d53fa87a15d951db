"""mass-mismatch on the simulated rig, through the real drivers: against the ring model.

The truth is computed here from :mod:`labgyro.ring` alone: the drive resonance (the
peak of |H11|, what the anti-nodal probe at the drive anti-node sees) of
``modal_system`` with ``point_mass_matrix`` for the same fraction and angle, with the
ring's constants and damping ratio taken from the world; the nodal probe at 45 deg sees
q2, the peak of |H21|. The angles are this file's own reading of Figure 5.10.

Resolution: the protocol's fine step is 0.02 Hz and it refines each peak by the SDOF
fit; its module claims the anti-nodal resonances within 0.002 Hz of the model
(:data:`CLAIMED_HZ`; measured at most 0.0005 Hz). The nodal probe's two peaks overlap
(0.11 Hz apart at 2.5 %), which biases its three-point fit by up to 0.004 Hz: it is held
to half the fine step.
"""

import json
import math
import time

import numpy as np
import pytest

from labgyro.errors import InputError
from labgyro.rig import build_rig
from labgyro.ring import drive_resonance, modal_system, point_mass_matrix
from labgyro.storage.reader import RunReader
from labgyro.storage.schema import RunStatus
from protocols.base import dry_run, run_protocol
from protocols.mass_mismatch import LOCATIONS, grid, refinement, resonance
from protocols.registry import get_protocol
from protocols.segments import read_segments

from .conftest import simulated_config
from .test_safety import assert_safe

#: Figure 5.10 as this test reads it: point -> degrees from the drive anti-node.
ANGLES_DEG = {1: 45.0, 2: 67.5, 3: 90.0, 4: 135.0, 5: 157.5, 6: 180.0}
#: What the protocol's module claims for the anti-nodal resonance, Hz.
CLAIMED_HZ = 0.002
#: Half the default fine step, Hz.
HALF_STEP_HZ = 0.01
#: The quick runs: every point with 2.5 %, over the band that holds its resonances.
QUICK_RANGE = {"masses": "2.5", "start": "9.9", "stop": "10.6"}


def model_resonance(rig, fraction, angle, *, response=0):
    """The model's resonance (Hz) seen by the anti-nodal (0) or nodal (1) probe."""
    ring = rig.world.ring
    system = modal_system(
        ring.constants,
        damping_ratio=ring.damping_ratio,
        mass_matrix=point_mass_matrix(fraction, angle, mode=ring.geometry.mode),
    )
    return drive_resonance(system, response=response) / (2.0 * math.pi)


def _check_resonances(rig, rows):
    """(a): every curve's anti-nodal resonance within the claim; the nodal probe's too."""
    errors = []
    for row in rows:
        fraction, angle = row["mass_percent"] / 100.0, math.radians(row["angle_deg"])
        truth = model_resonance(rig, fraction, angle)
        assert row["antinode_resonance_hz"] == pytest.approx(truth, abs=CLAIMED_HZ), row
        assert not row["antinode_at_edge"] and not row["node_at_edge"]
        errors.append(row["antinode_resonance_hz"] - truth)
        if row["location"] in (2, 5):  # the configurations couple: both probes see a peak
            nodal = model_resonance(rig, fraction, angle, response=1)
            assert row["node_resonance_hz"] == pytest.approx(nodal, abs=HALF_STEP_HZ), row
        else:  # decoupled at rest: the nodal probe sees noise only
            assert row["node_resonance_hz"] is None, row
    return np.array(errors)


def _check_order(rows, rig):
    """(b): the points ordered as the model orders them (equivalent points aside)."""
    found = {row["location"]: row["antinode_resonance_hz"] for row in rows}
    fraction = rows[0]["mass_percent"] / 100.0
    truth = {n: model_resonance(rig, fraction, math.radians(ANGLES_DEG[n])) for n in found}
    for i in found:
        for j in found:
            if truth[i] - truth[j] > 2.0 * CLAIMED_HZ:
                assert found[i] > found[j], (i, j, found, truth)
    # the model: highest with the mass at a node, the anti-nodes at the lower natural
    # frequency, and the mid-points lowest, a little below it (the two modes interfere)
    highest = max(truth.values())
    lowest = min(truth.values())
    assert {n for n in found if truth[n] > highest - CLAIMED_HZ} <= {1, 4}
    assert max(found, key=found.get) in (1, 4)
    assert min(found, key=found.get) in {n for n in found if truth[n] < lowest + CLAIMED_HZ}
    assert min(found, key=found.get) in (2, 5)


@pytest.fixture(scope="module")
def quick_run(tmp_path_factory):
    """The baseline and all six points with 2.5 %, the default steps, over 9.9-10.6 Hz."""
    with build_rig(simulated_config()) as rig:
        started = time.perf_counter(), rig.world.time
        outcome = run_protocol(
            get_protocol("mass-mismatch"),
            rig,
            QUICK_RANGE,
            directory=tmp_path_factory.mktemp("mm"),
        )
        wall, rig_s = time.perf_counter() - started[0], rig.world.time - started[1]
        yield rig, outcome, wall, rig_s


def test_the_locations_are_figure_5_10_as_read():
    assert {n: round(math.degrees(loc.angle), 9) for n, loc in LOCATIONS.items()} == ANGLES_DEG
    assert [LOCATIONS[n].kind.split(",")[0] for n in (1, 2, 3)] == [
        "node",
        "mid-point",
        "anti-node",
    ]
    assert LOCATIONS[6].kind == "anti-node, excitation point"  # the second magnet, 180 deg


def test_the_truth_is_the_worlds_own(rig):
    """The independent computation agrees with the world's truth with the mass placed."""
    for degrees in ANGLES_DEG.values():
        rig.world.ring.set_point_mass(0.05, math.radians(degrees))
        world = rig.world.truth(0.0).drive_resonance_hz
        assert model_resonance(rig, 0.05, math.radians(degrees)) == pytest.approx(world, abs=1e-9)
    rig.world.ring.set_point_mass(0.0, 0.0)
    # theory.md: 2.5 % gives 10.198 Hz at the anti-node and 10.348 Hz at a node
    assert model_resonance(rig, 0.025, math.radians(90.0)) == pytest.approx(10.198, abs=5e-4)
    assert model_resonance(rig, 0.025, math.radians(45.0)) == pytest.approx(10.348, abs=5e-4)


def test_each_resonance_is_the_models_within_the_resolution(quick_run):
    rig, outcome, wall, rig_s = quick_run
    assert outcome.status is RunStatus.COMPLETE, outcome.reason
    rows = outcome.result.summary["table"]
    assert [row["location"] for row in rows] == [0, 1, 2, 3, 4, 5, 6]
    assert rows[0]["antinode_resonance_hz"] == pytest.approx(
        model_resonance(rig, 0.0, 0.0), abs=CLAIMED_HZ
    )
    errors = _check_resonances(rig, rows)
    print(
        f"\n2.5 %: anti-nodal errors {np.round(errors * 1e3, 2)} mHz; {rig_s:.0f} s of rig "
        f"time in {wall:.1f} s ({rig_s / wall:.0f} x real time)"
    )


def test_the_points_are_ordered_as_the_model_orders_them(quick_run):
    rig, outcome, _, _ = quick_run
    rows = [row for row in outcome.result.summary["table"] if row["location"]]
    _check_order(rows, rig)
    found = {row["location"]: row["antinode_resonance_hz"] for row in rows}
    # symmetric counterparts a quarter turn apart agree (the thesis: "similar")
    for k in (1, 2, 3):
        assert found[k] == pytest.approx(found[k + 3], abs=CLAIMED_HZ)


def test_the_mass_is_removed_and_the_rig_is_safe_at_the_end(quick_run):
    rig, outcome, _, _ = quick_run
    assert rig.world.ring.point_mass == (0.0, 0.0)
    assert rig.world.truth(0.0).point_mass_fraction == 0.0
    assert_safe(rig)
    with RunReader(outcome.run_file) as reader:
        assert reader.status is RunStatus.COMPLETE
        table = [e.command for e in reader.events() if e.instrument.startswith("Aerosmith")]
        assert table[-1].startswith("STO")


def test_the_prompts_are_logged_in_order_with_the_point_and_the_mass(quick_run):
    _, outcome, _, _ = quick_run
    with RunReader(outcome.run_file) as reader:
        events = reader.events()
    prompts = [
        (k, json.loads(e.command)) for k, e in enumerate(events) if e.instrument == "operator"
    ]
    assert [p["title"] for _, p in prompts] == (
        ["Check the ring"] + ["Place the mass"] * 6 + ["Remove the mass"]
    )
    assert all(events[k].reply == "confirmed" for k, _ in prompts)
    for (_, prompt), number in zip(prompts[1:7], range(1, 7), strict=True):
        text = prompt["instruction"]
        assert f"point {number} " in text
        assert f"{ANGLES_DEG[number]:g} deg" in text
        assert "2.5 %" in text
    # each curve's records come after its prompt and before the next one
    boundaries = [k for k, _ in prompts]
    for k, event in enumerate(events):
        if event.instrument != "protocol" or '"segment"' not in event.command:
            continue
        curve = json.loads(event.command)["curve"]
        assert boundaries[curve] < k < boundaries[curve + 1]
    # the generator is at its minimum whenever the operator's hands are at the ring
    for k, _ in prompts[1:]:
        amplitude = [
            e.command for e in events[:k] if e.instrument.startswith("SRS") and "AMPL" in e.command
        ][-1]
        assert amplitude.replace(" ", "").startswith("AMPL0.01VP"), amplitude


def test_results_and_figures(quick_run):
    _, outcome, _, _ = quick_run
    result = outcome.result
    assert set(result.figures) == {"curves-2.5pct", "resonance"}
    anti_13, anti_46, nodal = result.figures["curves-2.5pct"]
    assert [c.label for c in anti_13.curves] == [
        "no mismatch",
        "point 1 (45 deg, node)",
        "point 2 (67.5 deg, mid-point)",
        "point 3 (90 deg, anti-node)",
    ]
    assert len(anti_46.curves) == 4 and len(nodal.curves) == 7
    (figure_5_14,) = result.figures["resonance"]
    assert len(figure_5_14.curves) == 6
    assert figure_5_14.curves[0].x.tolist() == [0.0, 2.5]
    with RunReader(outcome.run_file) as reader:
        stored = reader.results()["mass-mismatch-001"].result.arrays
        table = result.summary["table"]
        assert stored["antinode_resonance_hz"].values.tolist() == pytest.approx(
            [row["antinode_resonance_hz"] for row in table]
        )
        assert stored["curve_location"].values.tolist() == [0, 1, 2, 3, 4, 5, 6]
        frequencies = stored["frequency_hz"].values
        assert frequencies.shape[0] == 7 and np.nanmin(frequencies) == pytest.approx(9.9)
        segments = read_segments(reader, "step")
        assert {s.tags["stage"] for s in segments} == {"coarse", "fine"}
        assert all(s.stop - s.start == 5000 for s in segments)
    assert result.lines[0].split() == ["location", "nodal", "probe", "anti-nodal"]
    assert "not detected" in result.lines[1]  # the baseline's nodal probe sees noise only


@pytest.mark.slow
def test_the_default_run_reproduces_the_model_for_every_point_and_mass(tmp_path):
    """The protocol's defaults: 9-11 Hz, 0.1 Hz coarse and 0.02 Hz fine, 6 points x 3 masses."""
    with build_rig(simulated_config()) as rig:
        protocol = get_protocol("mass-mismatch")
        planned = dry_run(protocol, rig.config, {}, rehearse=False).duration_s
        started, rig_started = time.perf_counter(), rig.world.time
        outcome = run_protocol(protocol, rig, {}, directory=tmp_path)
        wall, rig_s = time.perf_counter() - started, rig.world.time - rig_started
        assert outcome.status is RunStatus.COMPLETE, outcome.reason
        rows = outcome.result.summary["table"]
        assert len(rows) == 19
        errors = _check_resonances(rig, rows)
        for percent in (2.5, 5.0, 10.0):
            _check_order([row for row in rows if row["mass_percent"] == percent], rig)
        # Figure 5.14: at every point the resonance falls as the mass grows
        for number in ANGLES_DEG:
            curve = [rows[0]] + [row for row in rows if row["location"] == number]
            found = [row["antinode_resonance_hz"] for row in curve]
            assert np.all(np.diff(found) < 0.0), (number, found)
        assert rig.world.ring.point_mass == (0.0, 0.0)
        assert_safe(rig)
    assert rig_s <= planned
    print(
        f"\ndefault run: {rig_s:.0f} s of rig time (planned at most {planned:.0f} s) in "
        f"{wall:.0f} s ({rig_s / wall:.0f} x real time); largest anti-nodal error "
        f"{np.max(np.abs(errors)) * 1e3:.2f} mHz"
    )


# -- the plan and the helpers, without the rig ---------------------------------------------


def test_the_default_plan_is_checked_and_timed():
    plan = dry_run(get_protocol("mass-mismatch"), simulated_config(), {}, rehearse=False)
    curves = [s for s in plan.steps if type(s).__name__ == "SteppedSine"]
    assert len(curves) == 19
    assert curves[0].coarse == grid(9.0, 11.0, 0.1) and len(curves[0].coarse) == 21
    # at most 21 coarse + 2 x 21 fine frequencies per curve, 20 s each, the first 15 s more
    assert plan.duration_s == pytest.approx(19 * ((21 + 42) * 20.0 + 15.0))
    asks = [s.prompt for s in plan.steps if type(s).__name__ == "Ask"]
    assert asks[1].action == {"place_mass": {"fraction": 0.025, "angle": math.radians(45.0)}}
    assert asks[-1].action == {"remove_mass": {}}


@pytest.mark.parametrize(
    ("given", "expected"),
    [
        ({"start": "11", "stop": "9"}, "start 11 Hz must be below stop 9 Hz"),
        ({"fine_step": "0.2"}, "fine step 0.2 Hz must be below the coarse step 0.1 Hz"),
        ({"locations": "1,3,1"}, "locations: 1 appears more than once"),
        ({"locations": "7"}, "above the maximum 6"),
        ({"stop": "9.1"}, "a resonance needs at least 3"),
        ({"amplitude": "8"}, "excitation amplitude 8 Vpp exceeds the rig's limit 5 Vpp"),
    ],
)
def test_bad_plans_are_refused_before_anything_moves(given, expected):
    with pytest.raises(InputError, match=expected):
        dry_run(get_protocol("mass-mismatch"), simulated_config(), given)


def test_refinement_covers_both_peaks_on_the_fine_grid():
    f = np.array(grid(9.0, 11.0, 0.1))
    a = np.exp(-(((f - 9.6) / 0.1) ** 2)) + 0.9 * np.exp(-(((f - 10.2) / 0.1) ** 2))
    fine = refinement(f, a, start=9.0, stop=11.0, fine_step=0.02, span=0.2, peaks=2)
    assert fine[0] == pytest.approx(9.42) and fine[-1] == pytest.approx(10.38)
    assert not any(abs(x - round(x, 1)) < 1e-9 for x in fine)  # coarse points not repeated
    assert len(fine) == 2 * 16
    assert refinement(f, a, start=9.0, stop=11.0, fine_step=0.0, span=0.2, peaks=2) == []


def test_the_higher_of_two_peaks_is_the_resonance_and_noise_is_none():
    f = np.linspace(9.0, 11.0, 101)

    def sdof(fn, height):
        return height / np.sqrt((1 - (f / fn) ** 2) ** 2 + (0.01 * f / fn) ** 2)

    found = resonance(f, np.maximum(sdof(9.7, 1.0), sdof(10.3, 1.1)))
    assert found.frequency_hz == pytest.approx(10.3, abs=0.002)
    assert len(found.peaks_hz) == 2
    assert math.isnan(resonance(f, sdof(10.3, 1.0), detected=False).frequency_hz)
    edge = resonance(f, np.exp(-f)).resonance
    assert edge.at_edge and edge.frequency_hz == 9.0
