"""rate-linearity on the simulated rig, through the real drivers: against the ring model.

The truth is the model's steady state at each table rate, computed here from the
world's parts and not from the protocol: q = H(w) F with H the receptance of
``rig.world.ring.system(rate)`` at the drive frequency, F the modal force per volt
of the magnets times the generator's amplitude (Vpp / 2), and each probe's reading
2 |shape . q|, shape = sinc(2 delta) [cos 2 theta, sin 2 theta] for a probe at theta
with spot half-angle delta.

Tolerance, per rate and probe: 5 x the peak-to-peak spread that the probe noise gives a
sine fit (2 s sqrt(2 / N): s = probe noise / sensitivity = 1 mV / (10 V/mm) = 0.1 um,
N = 10 000 samples: 2.8 nm), plus 0.5 % of the model's amplitude for what settling
leaves (the default 20 s is 6.5 ring time constants: e^-6.5 = 0.15 % of the change in
the complex response) and the ring-up from rest at the first rate (measured 0.05 %).
The largest error measured is 0.85 % at the smallest amplitude (anti-node, 500 deg/s,
0.49 um, i.e. 1.5 noise spreads).
"""

import math

import numpy as np
import pytest

from labgyro.analysis.amplitude import linearity
from labgyro.rig import build_rig
from labgyro.storage.reader import RunReader
from labgyro.storage.schema import RunStatus
from protocols.base import dry_run, run_protocol
from protocols.registry import get_protocol
from protocols.segments import read_segments

from .conftest import simulated_config
from .test_safety import assert_safe

DEFAULT_RATES_DEG_S = [50.0 * k for k in range(11)]


def model_peak_to_peak(rig, rate, frequency_hz=10.4, vpp=1.0):
    """(anti-node, node) steady-state peak-to-peak (m) the ring model predicts at ``rate``."""
    world = rig.world
    q = world.ring.system(rate).receptance(2.0 * math.pi * frequency_hz) @ (
        world.excitation.modal_force_per_volt * vpp / 2.0
    )
    readings = []
    for probe in world.settings.probes:
        spot = 2.0 * probe.spot_half_angle
        shape = (
            math.sin(spot) / spot * np.array([math.cos(2 * probe.angle), math.sin(2 * probe.angle)])
        )
        readings.append(2.0 * abs(shape @ q))
    return tuple(readings)


def noise_spread(rig, record_s=10.0):
    """The peak-to-peak spread noise alone gives a sine fit, m (the config's noise and gain)."""
    sensitivity = rig.config.daq.channels[0].sensitivity
    s = rig.config.simulation.probe_noise / sensitivity
    return 2.0 * s * math.sqrt(2.0 / (record_s * rig.config.daq.rate))


@pytest.fixture(scope="module")
def default_run(tmp_path_factory):
    """One run of the protocol's defaults (0-500 deg/s, 10.4 Hz, 1 Vpp)."""
    with build_rig(simulated_config()) as rig:
        outcome = run_protocol(
            get_protocol("rate-linearity"), rig, {}, directory=tmp_path_factory.mktemp("rl")
        )
        yield rig, outcome


def test_amplitudes_match_the_models_steady_state_at_every_rate(default_run):
    rig, outcome = default_run
    assert outcome.status is RunStatus.COMPLETE, outcome.reason
    summary = outcome.result.summary
    assert summary["rates_deg_s"] == pytest.approx(DEFAULT_RATES_DEG_S)
    spread = noise_spread(rig)
    for k, degrees in enumerate(summary["rates_deg_s"]):
        antinode, node = model_peak_to_peak(rig, math.radians(degrees))
        found = summary["antinode_peak_to_peak"][k], summary["node_peak_to_peak"][k]
        for what, truth, value in (("anti-node", antinode, found[0]), ("node", node, found[1])):
            tolerance = 5.0 * spread + 0.005 * truth
            assert abs(value - truth) <= tolerance, (what, degrees, value, truth)
    assert summary["drive_frequency_hz"] == pytest.approx([10.4] * 11, abs=1e-6)
    assert summary["excitation_vpp"] == pytest.approx([1.0] * 11, rel=1e-3)
    assert summary["unsettled_rates_deg_s"] == []


def test_the_node_is_still_at_rest_and_moves_once_the_table_turns(default_run):
    rig, outcome = default_run
    summary = outcome.result.summary
    node = summary["node_peak_to_peak"]
    # at rest the nodal probe sits on a node of the driven configuration: noise only
    assert node[0] < 5.0 * noise_spread(rig)
    assert summary["node_detected"] == [False] + [True] * 10
    # rotating, the Coriolis force feeds the second configuration: a thousand times more
    assert min(node[1:]) > 1000.0 * node[0]


def test_the_node_amplitude_grows_with_rate_while_the_split_is_within_the_bandwidth(
    rig,
    tmp_path,
):
    """Below ~ zeta omega / gamma (20 deg/s here) the nodal amplitude grows with the rate."""
    rates = (0.0, 4.0, 8.0, 12.0)
    given = {"rates": ",".join(f"{r:g}" for r in rates)}
    outcome = run_protocol(get_protocol("rate-linearity"), rig, given, directory=tmp_path)
    assert outcome.status is RunStatus.COMPLETE, outcome.reason
    node = outcome.result.summary["node_peak_to_peak"]
    truth = [model_peak_to_peak(rig, math.radians(r))[1] for r in rates]
    assert np.all(np.diff(truth) > 0.0)  # the model's trend over these rates
    assert np.all(np.diff(node) > 0.0)
    for value, expected in zip(node[1:], truth[1:], strict=True):
        assert value == pytest.approx(expected, rel=0.005, abs=5.0 * noise_spread(rig))


def test_linearity_metrics_are_those_of_the_models_amplitudes(default_run):
    rig, outcome = default_run
    summary = outcome.result.summary
    degrees = np.array(summary["rates_deg_s"])
    for key, index in (("antinode", 0), ("node", 1)):
        truth = [model_peak_to_peak(rig, math.radians(r))[index] for r in degrees]
        expected = linearity(degrees, truth, limit_percent=5.0)
        found = summary["linearity"][key]
        assert found["slope_per_deg_s"] == pytest.approx(expected.slope, rel=0.01)
        assert found["r_squared"] == pytest.approx(expected.r_squared, abs=0.01)
        assert found["nonlinearity_percent"] == pytest.approx(
            expected.nonlinearity_percent, rel=0.02
        )
        assert found["linear_up_to_deg_s"] == expected.linear_up_to


def test_results_figure_and_log_are_in_the_run_file(default_run):
    rig, outcome = default_run
    assert_safe(rig)
    with RunReader(outcome.run_file) as reader:
        assert reader.status is RunStatus.COMPLETE
        assert reader.metadata.protocol == "rate-linearity"
        stored = reader.results()["rate-linearity-001"].result.arrays
        assert stored["node_peak_to_peak"].values.tolist() == pytest.approx(
            outcome.result.summary["node_peak_to_peak"]
        )
        assert stored["node_peak_to_peak"].unit == "m"
        assert stored["rates_rad_s"].values == pytest.approx(np.radians(DEFAULT_RATES_DEG_S))
        segments = read_segments(reader, "rate")
        assert [round(math.degrees(s.tags["rate"]), 6) for s in segments] == DEFAULT_RATES_DEG_S
        assert all(s.stop - s.start == 10_000 for s in segments)
        table = [e.command for e in reader.events() if e.instrument.startswith("Aerosmith")]
        jogs = [c for c in table if c.startswith("JOG")]
        assert len(jogs) == 11
        assert table[-1].startswith("STO")
        generator = [e.command for e in reader.events() if e.instrument.startswith("SRS DS345")]
        assert any(c.startswith("FREQ") and "10.4" in c for c in generator)
    (panel,) = outcome.result.figures["linearity"]
    assert [c.label for c in panel.curves] == [
        "anti-nodal probe",
        "anti-nodal probe, line",
        "nodal probe",
        "nodal probe, line",
    ]


def test_a_settle_too_short_leaves_a_transient_error(tmp_path):
    """With 1 s of settling (a third of a time constant) the previous rate's vibration is
    still there: the readings are off by tens of percent and the records are flagged."""
    with build_rig(simulated_config()) as rig:
        given = {"rates": "0,50,100", "settle": "1", "record": "2"}
        outcome = run_protocol(get_protocol("rate-linearity"), rig, given, directory=tmp_path)
        summary = outcome.result.summary
        errors = [
            abs(
                summary["antinode_peak_to_peak"][k] / model_peak_to_peak(rig, math.radians(r))[0]
                - 1
            )
            for k, r in enumerate((0.0, 50.0, 100.0))
        ]
    assert max(errors) > 0.2
    assert summary["unsettled_rates_deg_s"] == [0.0, 50.0, 100.0]
    assert any("lengthen the settle time" in line for line in outcome.result.lines)


def test_the_dry_run_lists_every_rate_and_the_rig_time():
    plan = dry_run(get_protocol("rate-linearity"), simulated_config(), {}, rehearse=False)
    jogs = [s for s in plan.steps if type(s).__name__ == "Jog"]
    assert [round(math.degrees(s.rate), 6) for s in jogs] == DEFAULT_RATES_DEG_S
    # 11 x (20 s settle + 10 s record) plus the ramps at 360 deg/s^2 up and down
    assert plan.duration_s == pytest.approx(11 * 30.0 + 1000.0 / 360.0, rel=1e-9)
