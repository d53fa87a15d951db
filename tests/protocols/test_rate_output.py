"""rate-output on the simulated rig, through the real drivers, against the model's own truth.

The truths are computed here from the ring model, not from the protocol's code:

- Scale factor: at a constant rate Omega the steady-state modal response to the drive
  force F (modal force per volt times Vpp / 2) is q = H(w; Omega) F, with H the receptance
  of ``rig.world.ring.system(Omega)`` at the drive's w = 2 pi f. The node channel reads
  c . q, c = sinc(n delta) [cos n theta, sin n theta] the probe's spot-averaged shape
  (times the probe's over the channel's sensitivity, 1 here). The generator's
  v = (Vpp / 2) sin(phase) is the demodulation's reference cos(theta), so the channel's
  in-phase and quadrature amplitudes are X = Re(c . H F) and Y = -Im(c . H F).
- Noise: the probe adds white noise of sigma_v RMS per sample (1 mV), sigma = sigma_v / S
  in the channel's metres (S = 1e4 V/m). Each of X = 2 LP[s cos theta], Y = 2 LP[s sin
  theta] then carries white noise of two-sided PSD 4 sigma^2 / (2 fs) = 2 sigma^2 / fs
  below the low-pass cutoff, and so does their projection on a unit vector; divided by
  the scale factor K, the rate output's two-sided PSD is N^2 = 2 sigma^2 / (fs K^2), and
  its Allan deviation N / sqrt(tau) for tau well above the low-pass's time constant.
  That is N = 1.7e-5 rad/sqrt(s) = 0.059 deg/sqrt(h) on the default rig.
- Bias: the simulated ring has no bias mechanism unless a point mass is placed: the node
  probe sits exactly on the drive mode's node (cos 2 x 45 deg = 0), the magnets at 0 and
  180 deg force the drive coordinate only, the damping is the same for both modes, and
  the probes have no offset, so the output at zero rate is zero up to the noise. With a
  point mass the modes couple and the zero-rate output is what the receptance predicts.
"""

import json
import math

import numpy as np
import pytest

from labgyro.cli import main
from labgyro.errors import InputError
from labgyro.rig import build_rig
from labgyro.storage.reader import RunReader
from labgyro.storage.schema import RunStatus
from protocols import rate_output
from protocols.base import dry_run, run_protocol
from protocols.registry import get_protocol
from protocols.segments import Segment, column, read_segments

from .conftest import simulated_config

#: The test run: five rates within the linear range, settled for 8 ring time constants
#: (3.06 s each), 10 s per step, 300 s stationary: 525 s of rig time.
PLAN = {
    "rates": "-3,-1.5,0,1.5,3",
    "excite_settle": "25",
    "settle": "25",
    "step_time": "10",
    "stationary": "300",
}
RATES = np.radians([-3.0, -1.5, 0.0, 1.5, 3.0])
STEP_S, SETTLE_S, STATIONARY_S = 10.0, 25.0, 300.0
BANDWIDTH_HZ = 2.0  # the protocol's default


@pytest.fixture(scope="module")
def measured(tmp_path_factory):
    """One run of PLAN on the default simulated rig (seed 0); the rig stays open meanwhile."""
    with build_rig(simulated_config()) as rig:
        outcome = run_protocol(
            get_protocol("rate-output"), rig, PLAN, directory=tmp_path_factory.mktemp("rate")
        )
        assert outcome.status is RunStatus.COMPLETE, outcome.reason
        yield rig, outcome


# -- the model's truth ---------------------------------------------------------------------


def model_amplitudes(rig, rates, probe="node", amplitude_vpp=1.0):
    """(X, Y): steady-state in-phase and quadrature amplitudes of ``probe``'s channel."""
    world = rig.world
    settings = next(p for p in world.settings.probes if p.name == probe)
    channel = next(c for c in rig.daq.channels if c.name == probe)
    n = world.ring.geometry.mode
    spot = n * settings.spot_half_angle
    shape = (math.sin(spot) / spot) * np.array(
        [math.cos(n * settings.angle), math.sin(n * settings.angle)]
    )
    shape *= settings.sensitivity / channel.sensitivity
    force = world.excitation.modal_force_per_volt * amplitude_vpp / 2.0
    w = 2.0 * math.pi * world.generator.frequency
    response = np.array([shape @ world.ring.system(rate).receptance(w) @ force for rate in rates])
    return response.real, -response.imag


def model_line(rates, x, y):
    """Axis angle (rad, in [0, pi)), K, b, nonlinearity % of (X, Y) against rate, by numpy."""
    angle = math.atan2(np.polyfit(rates, y, 1)[0], np.polyfit(rates, x, 1)[0]) % math.pi
    output = x * math.cos(angle) + y * math.sin(angle)
    k, b = np.polyfit(rates, output, 1)
    fitted = k * rates + b
    return angle, k, b, 100.0 * np.max(np.abs(output - fitted)) / np.max(np.abs(fitted))


def predicted_arw(rig, scale_factor, probe="node"):
    """N = sqrt(2 / fs) sigma / |K|, rad/sqrt(s), for the probe's white noise (module doc)."""
    settings = next(p for p in rig.world.settings.probes if p.name == probe)
    channel = next(c for c in rig.daq.channels if c.name == probe)
    sigma = settings.noise / channel.sensitivity
    return math.sqrt(2.0 / rig.daq.rate) * sigma / abs(scale_factor)


# -- scale factor --------------------------------------------------------------------------


def test_the_scale_factor_has_the_sign_and_size_the_receptance_gives(measured):
    rig, outcome = measured
    summary = outcome.result.summary
    angle, k, _, nonlinearity = model_line(RATES, *model_amplitudes(rig, RATES))
    assert summary["scale_factor_unit"] == "m/(rad/s)"
    assert summary["rates_deg_s"] == pytest.approx(np.degrees(RATES))
    # The Coriolis response lags the drive force by 90 deg at resonance and a positive rate
    # moves it to -quadrature: K < 0 with the axis oriented towards +quadrature.
    assert k < 0 and summary["scale_factor"] < 0
    assert math.degrees(angle) == pytest.approx(90.0, abs=0.01)
    assert summary["rate_axis_deg"] == pytest.approx(math.degrees(angle), abs=0.05)
    # Tolerance 0.3 %: the integrator's force hold errs by (w h)^2 / 12 = 1e-4, the settle
    # leaves e^-8.7 = 2e-4 of each 1.5 deg/s step, and the step means' noise gives 1e-4 on K.
    assert summary["scale_factor"] == pytest.approx(k, rel=3e-3)
    # The cubic compression of the open-loop ring, (Omega / 23 deg/s)^2: 0.5 % after the line,
    # measured to within the step means' noise (1e-4 of full scale each).
    assert summary["nonlinearity_percent"] == pytest.approx(nonlinearity, abs=0.05)
    assert summary["linear"]


def test_the_drive_runs_at_the_resonance(measured):
    rig, outcome = measured
    summary = outcome.result.summary
    assert summary["drive_frequency_hz"] == pytest.approx(10.4, abs=1e-6)
    x, y = model_amplitudes(rig, RATES, probe="antinode")  # reported: the staircase's mean
    assert summary["drive_amplitude"] == pytest.approx(math.hypot(x.mean(), y.mean()), rel=1e-3)
    assert summary["drive_phase_deg"] == pytest.approx(90.0, abs=0.5)


# -- bias ----------------------------------------------------------------------------------


def test_the_bias_is_zero_within_the_noise(measured):
    rig, outcome = measured
    summary = outcome.result.summary
    _, k, b, _ = model_line(RATES, *model_amplitudes(rig, RATES))
    assert abs(b / k) < 1e-12  # the model's own bias: none
    arw = predicted_arw(rig, k)
    # Each step's mean covers 10 s less 3 / bandwidth of filter edges: N / sqrt(7 s) each;
    # the line's intercept over five steps symmetric about 0 is their mean. The settle
    # leaves at most 1.5 deg/s e^-(26.5 / 3.06) 3.06 / 7 = 1e-4 deg/s.
    window = STEP_S - 2 * rate_output.EDGE_TIME_CONSTANTS / BANDWIDTH_HZ
    intercept_sd = math.degrees(arw / math.sqrt(window) / math.sqrt(RATES.size))
    assert abs(summary["bias_deg_s"]) < 4.0 * intercept_sd + 1e-4
    # The stationary record alone: its mean over ~300 s, N / sqrt(T).
    mean_sd = math.degrees(arw / math.sqrt(summary["stationary_duration_s"]))
    assert abs(summary["stationary_bias_deg_s"]) < 4.0 * mean_sd
    assert summary["stationary_bias_std_deg_s"] == pytest.approx(mean_sd, rel=0.15)
    assert abs(summary["quadrature_error"]) < 4.0 * intercept_sd * abs(k) * math.pi / 180


# -- Allan deviation -----------------------------------------------------------------------


def test_the_allan_deviation_falls_as_the_white_probe_noise_predicts(measured):
    rig, outcome = measured
    summary = outcome.result.summary
    _, k, _, _ = model_line(RATES, *model_amplitudes(rig, RATES))
    arw = predicted_arw(rig, k)
    assert arw * rate_output.DEG_SQRT_H == pytest.approx(0.059, rel=0.01)
    with RunReader(outcome.run_file) as reader:
        stored = reader.results()["rate-output-001"].result.arrays
    tau = stored["tau_s"].values
    deviation = stored["allan_deviation_rad_s"].values
    lower, upper = stored["allan_lower_rad_s"].values, stored["allan_upper_rad_s"].values
    samples = stored["rate_output_rad_s"].values.size
    # Above two low-pass time constants and with at least 10 clusters: white rate noise.
    white = (tau >= 2.0 / BANDWIDTH_HZ) & (tau * summary["output_rate_hz"] * 10 <= samples)
    assert white.sum() >= 4
    expected = arw / np.sqrt(tau[white])
    one_sigma = (upper[white] - lower[white]) / 2.0
    # Each point within 3 of its own 68 % half-widths (chi-square, white noise) plus the
    # low-pass's share at the shortest of these taus (3 %).
    assert np.all(np.abs(deviation[white] - expected) < 3.0 * one_sigma + 0.03 * expected)
    slope = np.polyfit(np.log(tau[white]), np.log(deviation[white]), 1)[0]
    assert slope == pytest.approx(-0.5, abs=0.1)
    # ARW read off the -1/2 line at tau = 1 s: 40 white-noise records of 300 s through the
    # same demodulation and reading gave 0.967 +- 0.044 of the prediction (the -3 % is
    # the low-pass's share at tau = 1-2 s); 15 % is beyond 3 sigma of that.
    found = summary["angle_random_walk_deg_per_sqrt_h"]
    assert found == pytest.approx(arw * rate_output.DEG_SQRT_H, rel=0.15)
    assert summary["angle_random_walk_taus_s"][0] >= 2.0 / BANDWIDTH_HZ


def test_the_bias_instability_is_the_white_noise_floor_at_the_longest_tau(measured):
    rig, outcome = measured
    summary = outcome.result.summary
    _, k, _, _ = model_line(RATES, *model_amplitudes(rig, RATES))
    arw = predicted_arw(rig, k)
    # White noise has no flicker floor: the deviation keeps falling, and the smallest
    # one read (at the longest tau with 10 clusters) over 0.664 is an upper bound. At that
    # tau the deviation holds ~26 degrees of freedom (14 % sd; the same 40 records gave
    # 1.00 +- 0.16 of N / sqrt(tau) / 0.664): within 50 %.
    tau = summary["bias_instability_tau_s"]
    assert tau >= 0.05 * STATIONARY_S  # read at the long end, not in the white region
    expected = arw / math.sqrt(tau) / 0.664 * rate_output.DEG_H
    assert summary["bias_instability_deg_h"] == pytest.approx(expected, rel=0.5)


def test_the_noise_term_fit_finds_the_white_probe_noise_and_stores_its_terms(measured):
    """The simulated rig's only noise is white probe noise: the IEEE 952 fit resolves the
    angle random walk, with an interval (68 %) within three of its widths of the
    prediction (the low-pass takes 3 % at the shortest taus fitted, as for the reading),
    and leaves bias instability, rate random walk and ramp unresolved."""
    rig, outcome = measured
    summary = outcome.result.summary
    _, k, _, _ = model_line(RATES, *model_amplitudes(rig, RATES))
    predicted = predicted_arw(rig, k) * rate_output.DEG_SQRT_H
    rows = {row["symbol"]: row for row in summary["noise_terms"]}
    assert list(rows) == ["Q", "N", "B", "K", "R"]
    n = rows["N"]
    assert n["unit"] == "deg/sqrt(h)" and n["unit_si"] == "rad/sqrt(s)"
    assert n["resolved"] and n["slope"] == -0.5
    assert n["value"] == pytest.approx(n["value_si"] * rate_output.DEG_SQRT_H)
    assert abs(n["value"] - predicted) < 3.0 * n["std"] + 0.03 * predicted
    assert n["lower"] < n["value"] < n["upper"]
    assert not any(rows[symbol]["resolved"] for symbol in ("K", "R"))
    assert summary["noise_terms_taus_s"][0] >= 2.0 / BANDWIDTH_HZ
    assert summary["noise_terms_seed"] == rate_output.NOISE_TERMS_SEED
    assert any(line.startswith("  angle random walk: N = ") for line in outcome.result.lines)
    json.dumps(summary["noise_terms"])


# -- the run file ---------------------------------------------------------------------------


def test_segments_results_and_commands_are_in_the_run_file(measured):
    _, outcome = measured
    with RunReader(outcome.run_file) as reader:
        assert reader.status is RunStatus.COMPLETE
        staircase = read_segments(reader, "staircase")
        assert [s.tags["rate"] for s in staircase] == pytest.approx(RATES)
        assert all(s.stop - s.start == STEP_S * reader.rate for s in staircase)
        (stationary,) = read_segments(reader, "stationary")
        assert stationary.tags["rate"] == 0.0
        assert stationary.stop - stationary.start == STATIONARY_S * reader.rate
        stored = reader.results()["rate-output-001"].result
        assert stored.signal == "allan_deviation_rad_s"
        assert stored.arrays["scale_factor"].unit == "m/(rad/s)"
        assert float(stored.arrays["scale_factor"].values) == outcome.result.summary["scale_factor"]
        commands = [e.command for e in reader.events() if e.instrument.startswith("Aerosmith")]
        assert sum(c.startswith("JOG") for c in commands) == RATES.size + 1
        assert commands[-1].startswith("STO")
        generator = [e.command for e in reader.events() if e.instrument.startswith("SRS DS345")]
        assert any(c.startswith("FREQ 10.4") for c in generator)
    json.dumps(outcome.result.summary)  # JSON-ready


def test_a_long_record_is_demodulated_in_pieces_without_seams(measured, monkeypatch):
    """A record of hours is demodulated piece by piece: the pieces join the one-pass result."""
    _, outcome = measured
    with RunReader(outcome.run_file) as reader:
        (stationary,) = read_segments(reader, "stationary")
        segment = Segment("stationary", stationary.start, stationary.start + 120_000, {})
        channels, reference = (column(reader, "node"),), column(reader, "excitation")
        whole, _ = rate_output._demodulated(reader, segment, channels, reference, 2.0, 100)
        monkeypatch.setattr(rate_output, "CHUNK_S", 37.0)  # 3.2 pieces of 120 s
        pieces, _ = rate_output._demodulated(reader, segment, channels, reference, 2.0, 100)
    assert pieces.shape == whole.shape == (2, 1200)
    assert np.max(np.abs(pieces - whole)) < 1e-3 * whole.std()


# -- with a point mass: a quadrature error across the axis, rejected -----------------------


def test_a_point_mass_turns_the_axis_and_its_quadrature_error_is_rejected(tmp_path):
    """0.1 % of the ring's mass at 22.5 deg: the zero-rate output the receptance predicts
    lies across the rate axis, so the projection keeps it out of the bias."""
    with build_rig(simulated_config()) as rig:
        rig.world.ring.set_point_mass(1e-3, math.radians(22.5))
        plan = {"rates": "-2,0,2", "settle": "25", "step_time": "6", "stationary": "10"}
        outcome = run_protocol(get_protocol("rate-output"), rig, plan, directory=tmp_path)
        assert outcome.status is RunStatus.COMPLETE, outcome.reason
        rates = np.radians([-2.0, 0.0, 2.0])
        x, y = model_amplitudes(rig, rates)
    summary = outcome.result.summary
    angle, k, b, _ = model_line(rates, x, y)
    assert math.degrees(angle) == pytest.approx(101.3, abs=0.1)  # turned by 11 deg
    assert summary["rate_axis_deg"] == pytest.approx(math.degrees(angle), abs=0.3)
    assert summary["scale_factor"] == pytest.approx(k, rel=5e-3)
    across = float(np.mean(-x * math.sin(angle) + y * math.cos(angle)))
    assert abs(across) > 100 * abs(b)  # the mass's response lies almost all across the axis
    assert summary["quadrature_error"] == pytest.approx(across, rel=0.01)
    # The bias on the axis, 7e-4 deg/s in the model, within the step means' noise
    # (N / sqrt(3 s) / sqrt(3) = 3e-4 deg/s sd) and the settle's residue.
    assert summary["bias_deg_s"] == pytest.approx(math.degrees(b / k), abs=1.5e-3)


# -- the plan ------------------------------------------------------------------------------


def test_the_plan_and_its_duration():
    plan = dry_run(get_protocol("rate-output"), simulated_config(), PLAN, rehearse=False)
    ramps = (3.0 + 4 * 1.5 + 3.0) / 360.0  # deg/s over the 360 deg/s^2 limit
    assert plan.duration_s == pytest.approx(25 + 6 * 25 + 5 * 10 + 300 + ramps)
    default = dry_run(get_protocol("rate-output"), simulated_config(), {}, rehearse=False)
    assert default.values["drive_frequency"] == 10.4
    assert default.values["amplitude"] == 1.0


@pytest.mark.parametrize(
    ("given", "expected"),
    [
        ({"rates": "0,0,0"}, "at least 3 rates, at least 2 of them distinct"),
        ({"rates": "-1,1"}, "at least 3 rates"),
        ({"bandwidth": "6"}, "below half the output rate 10 Hz"),
        ({"bandwidth": "4", "output_rate": "20"}, "at most a quarter of the drive frequency"),
        ({"step_time": "1", "bandwidth": "0.5"}, "at least two low-pass time constants"),
        ({"stationary": "1"}, "below the minimum 10s"),
        ({"rates": "0,600,1"}, "above the maximum 500deg/s"),
        ({"sense": "gap"}, "no DAQ channel 'gap'"),
    ],
)
def test_invalid_plans_are_refused(given, expected):
    with pytest.raises(InputError, match=expected):
        dry_run(get_protocol("rate-output"), simulated_config(), given)


def test_the_cli_prints_the_json_and_writes_both_figures(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    quick = {
        "rates": "-1,0,1",
        "excite_settle": "20",
        "settle": "20",
        "step_time": "4",
        "stationary": "60",
    }
    arguments = ["run", "rate-output", "--sim", "--json"]
    for key, value in quick.items():
        arguments += ["--param", f"{key}={value}"]
    status = main(arguments)
    document = json.loads(capsys.readouterr().out)
    assert status == 0, document
    assert document["status"] == "complete"
    results = document["results"]
    assert results["scale_factor_unit"] == "m/(rad/s)"
    assert results["rates_deg_s"] == pytest.approx([-1.0, 0.0, 1.0])
    assert results["scale_factor"] == pytest.approx(-2.63e-4, rel=0.01)
    names = sorted(figure.rsplit("-", 1)[-1] for figure in document["figures"])
    assert names == ["allan.png", "staircase.png"]
    assert all((tmp_path / figure).stat().st_size > 10_000 for figure in document["figures"])


# -- long -----------------------------------------------------------------------------------


@pytest.mark.slow
def test_two_hours_stationary_give_the_predicted_arw_to_a_few_percent(tmp_path):
    """The defaults with a 2 h stationary record (12 pieces): ARW within 8 % (3 sigma)."""
    with build_rig(simulated_config()) as rig:
        outcome = run_protocol(
            get_protocol("rate-output"), rig, {"stationary": "2h"}, directory=tmp_path
        )
        assert outcome.status is RunStatus.COMPLETE, outcome.reason
        rates = np.radians([-3.0, -2.0, -1.0, 0.0, 1.0, 2.0, 3.0])
        _, k, _, _ = model_line(rates, *model_amplitudes(rig, rates))
        arw = predicted_arw(rig, k)
    summary = outcome.result.summary
    assert summary["scale_factor"] == pytest.approx(k, rel=2e-3)
    assert summary["angle_random_walk_deg_per_sqrt_h"] == pytest.approx(
        arw * rate_output.DEG_SQRT_H, rel=0.08
    )
    mean_sd = math.degrees(arw / math.sqrt(summary["stationary_duration_s"]))
    assert abs(summary["stationary_bias_deg_s"]) < 4.0 * mean_sd
