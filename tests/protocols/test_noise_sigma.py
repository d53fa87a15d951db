"""noise-sigma on the simulated rig: its sigma_a from the raw samples, its intervals' coverage,
and what the simulated ring does with rate (Figure 5.17).

1. sigma_a as the protocol stores it equals a computation in this file, in plain numpy, from
   the run file's raw samples (no labgyro.analysis code).
2. The intervals' coverage of theta = E[std of a 10-cycle window], over runs on simulated
   rigs with different seeds: the thesis's t interval over overlapping windows under-covers,
   the honest ones are near 95 %.
3. The trend with rate: the simulated rig does *not* reproduce Figure 5.17's decrease at
   the default settings (the probe noise floor dominates); the shaker's own share of sigma_a
   falls with rate at a fixed drive frequency because the drive is detuned from the falling
   natural frequency, not because a rotating ring damps fluctuation better.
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
from protocols.base import PlanError, dry_run, run_protocol
from protocols.registry import get_protocol
from protocols.segments import read_segments

from .conftest import simulated_config

PROTOCOL = get_protocol("noise-sigma")
#: The 0.975 quantile of Student's t with 9 degrees of freedom (the thesis's table).
T_975_9 = 2.2621571627409915
#: Seeds of the coverage runs: the default run, and the slow one.
FAST_SEEDS = range(1, 11)
SLOW_SEEDS = range(1, 101)


def _run(config, given=None, directory=None, **options):
    with build_rig(config) as rig:
        outcome = run_protocol(PROTOCOL, rig, given or {}, directory=directory, **options)
    assert outcome.status is RunStatus.COMPLETE, outcome.reason
    return outcome


# -- an independent sigma_a, in plain numpy -------------------------------------------------


def upward_crossings(x):
    """Upward zero crossings of a clean sine, as fractional sample indices.

    A crossing counts once the reference has been below -A/4 (A = sqrt(2) std) since the
    previous one, so a record starting just below zero on the way up does not start with a
    part cycle; its time is linearly interpolated between the samples either side.
    """
    steps = np.flatnonzero((x[:-1] < 0.0) & (x[1:] >= 0.0))
    low = np.flatnonzero(x < -0.25 * math.sqrt(2.0) * x.std())
    armed, previous = [], -1
    for step in steps:
        if np.any((low > previous) & (low <= step)):
            armed.append(step)
        previous = step
    steps = np.array(armed, dtype=int)
    return steps + x[steps] / (x[steps] - x[steps + 1])


def cubic_spline(y, t):
    """The not-a-knot cubic spline through y at 0, 1, 2, ..., evaluated at t.

    Second derivatives m: m[i-1] + 4 m[i] + m[i+1] = 6 (y[i-1] - 2 y[i] + y[i+1]); not-a-knot
    at both ends (m[0] - 2 m[1] + m[2] = 0) makes m[1] and m[-2] the second differences.
    """
    n = y.size
    second = np.zeros(n)
    second[1:-1] = y[:-2] - 2.0 * y[1:-1] + y[2:]
    m = np.zeros(n)
    m[1], m[-2] = second[1], second[-2]
    rhs = 6.0 * second[2:-2]
    rhs[0] -= m[1]
    rhs[-1] -= m[-2]
    upper, solved = np.zeros(rhs.size), np.zeros(rhs.size)  # Thomas algorithm, diagonal 4
    upper[0], solved[0] = 0.25, rhs[0] / 4.0
    for k in range(1, rhs.size):
        pivot = 4.0 - upper[k - 1]
        upper[k], solved[k] = 1.0 / pivot, (rhs[k] - solved[k - 1]) / pivot
    for k in range(rhs.size - 2, -1, -1):
        solved[k] -= upper[k] * solved[k + 1]
    m[2:-2] = solved
    m[0], m[-1] = 2.0 * m[1] - m[2], 2.0 * m[-2] - m[-3]
    i = np.clip(np.floor(t).astype(int), 0, n - 2)
    u = t - i
    v = 1.0 - u
    return v * y[i] + u * y[i + 1] + ((v**3 - v) * m[i] + (u**3 - u) * m[i + 1]) / 6.0


def independent_window_stds(reader, response, cycles=20, window_cycles=10, windows=10):
    """Per rate: (rate, window stds) from the run file's raw quiet and noisy samples."""
    names = reader.channel_names
    y, x = names.index(response), names.index("excitation")
    found = []
    pairs = zip(read_segments(reader, "quiet"), read_segments(reader, "noisy"), strict=True)
    for quiet, noisy in pairs:
        q = reader.samples_at(quiet.start, quiet.stop).data
        n = reader.samples_at(noisy.start, noisy.stop).data
        q_starts = upward_crossings(q[:, x])[: cycles + 1]
        n_starts = upward_crossings(n[:, x])[: cycles + 1]
        samples = np.arange(math.ceil(n_starts[0]), math.ceil(n_starts[-1]))
        # noisy cycle c onto quiet cycle c, linearly; the quiet record by its spline
        noise = n[samples, y] - cubic_spline(q[:, y], np.interp(samples, n_starts, q_starts))
        edges = np.ceil(n_starts - samples[0]).astype(int)
        stds = [noise[edges[w] : edges[w + window_cycles]].std() for w in range(windows)]
        found.append((quiet.tags["rate"], np.array(stds)))
    return found


@pytest.fixture(scope="module")
def generic_run(tmp_path_factory):
    """The default rates at 10.37 Hz: no cycle boundary falls on a whole sample (see below)."""
    directory = tmp_path_factory.mktemp("generic")
    return _run(simulated_config(seed=2), {"drive_frequency": "10.37"}, directory)


def test_sigma_a_equals_an_independent_computation_from_the_raw_samples(generic_run):
    """Tolerance 1e-6 (relative): the two crossing detectors differ by ~1e-8 sample (the
    protocol's removes the reference's mean over whole cycles first), which moves the noise
    output by (vibration amplitude) x (2 pi f / rate) x 1e-8 ~ 1e-13 m against a sigma_a of
    1.3e-7 m; the spline here equals scipy's to 1e-20 m. At exactly 10.4 Hz every 13th
    crossing falls on a whole sample (1250 samples = 13 periods), and which window that
    sample belongs to is decided by the same 1e-8 rounding: a window std then moves by
    ~1/(samples in a window), about 5e-4, hence the generic 10.37 Hz here."""
    summary = generic_run.result.summary
    with RunReader(generic_run.run_file) as reader:
        found = independent_window_stds(reader, "antinode")
    assert [rate for rate, _ in found] == pytest.approx(np.radians([0, 90, 180, 270, 360]))
    for k, (_, stds) in enumerate(found):
        sigma = stds.mean()
        half = T_975_9 * stds.std(ddof=1) / math.sqrt(stds.size)
        np.testing.assert_allclose(summary["window_stds"][k], stds, rtol=1e-6)
        assert summary["sigma_a"][k] == pytest.approx(sigma, rel=1e-6)
        assert summary["thesis_interval"][k] == pytest.approx([sigma - half, sigma + half], 1e-6)
        assert summary["thesis_dof"] == 9


# -- the default run: plan, storage, figure -------------------------------------------------


@pytest.fixture(scope="module")
def default_run(tmp_path_factory):
    from labgyro.gui.figures import save_figure

    directory = tmp_path_factory.mktemp("default")
    return _run(simulated_config(seed=1), {}, directory, save_figure=save_figure)


def test_quiet_and_noisy_records_at_each_rate_with_the_shaker_only_in_between(default_run):
    with RunReader(default_run.run_file) as reader:
        rate = reader.rate
        quiet, noisy = read_segments(reader, "quiet"), read_segments(reader, "noisy")
        shaker = [e for e in reader.events() if e.instrument == "KCF PA5100 (DAQ)"]
    rates = np.radians([0, 90, 180, 270, 360])
    assert [s.tags["rate"] for s in quiet] == pytest.approx(rates)
    assert [s.tags["rate"] for s in noisy] == pytest.approx(rates)
    assert all(s.tags["shaker_level"] == 1.0 for s in noisy)
    on = [e.time_s for e in shaker if e.command == "white_noise(1.0)"]
    off = [e.time_s for e in shaker if e.command == "off()"]
    assert len(on) == 5 and len(off) == 6  # the last one is the rig's safe state
    for k, (q, n, start, stop) in enumerate(zip(quiet, noisy, on, off[:5], strict=True)):
        # 22 cycles of 10.4 Hz at 1 kHz; the noise starts after the quiet record ends and
        # 10 s before the noisy one begins, and stops right after it
        assert q.stop - q.start == n.stop - n.start == round(22 / 10.4 * rate)
        assert q.stop / rate <= start <= n.start / rate - 10.0 + 1e-9
        assert n.stop / rate <= stop < n.stop / rate + 0.2
        if k:  # the ring had the 30 s settle to ring down from the previous rate's noise
            assert q.start / rate - off[k - 1] >= 30.0


def test_results_arrays_and_figure_are_stored(default_run):
    summary = default_run.result.summary
    assert summary["rates_deg_s"] == pytest.approx([0, 90, 180, 270, 360])
    assert summary["sigma_a_unit"] == "m" and summary["honest_method"] == "chi2-effective"
    with RunReader(default_run.run_file) as reader:
        stored = reader.results()["noise-sigma-001"].result.arrays
    assert stored["sigma_a"].unit == "m" and stored["rates_rad_s"].unit == "rad/s"
    np.testing.assert_allclose(stored["sigma_a"].values, summary["sigma_a"])
    np.testing.assert_allclose(
        stored["honest_low"].values, np.array(summary["honest_interval"])[:, 0]
    )
    np.testing.assert_allclose(
        stored["thesis_high"].values, np.array(summary["thesis_interval"])[:, 1]
    )
    assert stored["window_stds"].values.shape == (5, 10)
    for k, sigma in enumerate(summary["sigma_a"]):
        low, high = summary["thesis_interval"][k]
        assert low < sigma < high
    (figure,) = default_run.figures
    assert figure.name.endswith("-sigma.png") and figure.stat().st_size > 10_000
    panel = default_run.result.figures["sigma"][0]
    assert [c.symbol for c in panel.curves] == ["o", "_", "_", "_", "_"]


def test_the_cli_prints_sigma_a_as_json(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    arguments = ["run", "noise-sigma", "--sim", "--json", "--param", "rates=0"]
    status = main([*arguments, "--param", "honest=non-overlapping"])
    document = json.loads(capsys.readouterr().out)
    assert status == 0 and document["status"] == "complete"
    results = document["results"]
    assert results["rates_deg_s"] == [0.0] and results["honest_method"] == "non-overlapping"
    assert results["honest_dof"] == [1.0]  # two disjoint windows of 10 cycles in 20
    assert 1.2e-7 < results["sigma_a"][0] < 1.5e-7  # the probe-noise floor, see below


@pytest.mark.parametrize(
    ("given", "expected"),
    [
        ({"cycles": "15"}, "10 windows of 10 cycles, one cycle apart, need 19 cycles"),
        ({"cycles": "19", "honest": "non-overlapping"}, "needs at least 2 disjoint windows"),
        ({"honest": "bootstrap"}, "'bootstrap' is not one of chi2-effective, non-overlapping"),
        ({"shaker_level": "3"}, "shaker level 3 V exceeds the rig's limit 2 V"),
        ({"rates": "0,450", "amplitude": "6"}, "excitation amplitude 6 Vpp exceeds"),
        ({"response": "strain"}, "no DAQ channel 'strain'"),
    ],
)
def test_impossible_plans_are_refused_before_anything_moves(given, expected):
    with pytest.raises((PlanError, InputError), match=expected):
        dry_run(PROTOCOL, simulated_config(), given)


def test_the_default_plan_takes_under_four_minutes_of_rig_time():
    plan = dry_run(PROTOCOL, simulated_config(), {}, rehearse=False)
    # per rate: ramp + 30 s settle + 2 x 2.1 s records + 10 s shaker settle
    assert 5 * 44 < plan.duration_s < 5 * 45


# -- coverage ------------------------------------------------------------------------------


def seeded_runs(seeds, directory):
    """Per seed, the default protocol's summary with each honest method (one run per seed)."""
    values = PROTOCOL.resolve({})
    found = []
    for seed in seeds:
        outcome = _run(simulated_config(seed=seed), {}, directory)
        with RunReader(outcome.run_file) as reader:
            other = PROTOCOL.analyze(reader, {**values, "honest": "non-overlapping"}).summary
        found.append({"chi2-effective": outcome.result.summary, "non-overlapping": other})
        outcome.run_file.unlink()
    return found


def coverage(runs):
    """Coverage of theta by each interval, per rate, over seeds.

    theta = E[window std] for a rate is estimated, for each seed, by the mean of sigma_a over
    the *other* seeds (sigma_a is the mean of window stds, so unbiased for theta; the run's
    schedule, hence the sub-sample alignment of its records, is the same for every seed).
    """
    sigma = np.array([run["chi2-effective"]["sigma_a"] for run in runs])  # seeds x rates
    count = sigma.shape[0]
    theta = (sigma.sum(axis=0) - sigma) / (count - 1)
    covered = {}
    for name, method, key in (
        ("thesis", "chi2-effective", "thesis_interval"),
        ("chi2-effective", "chi2-effective", "honest_interval"),
        ("non-overlapping", "non-overlapping", "honest_interval"),
    ):
        bounds = np.array([run[method][key] for run in runs])  # seeds x rates x 2
        covered[name] = (bounds[..., 0] <= theta) & (theta <= bounds[..., 1])
    return sigma, covered


@pytest.fixture(scope="module")
def fast_runs(tmp_path_factory):
    return seeded_runs(FAST_SEEDS, tmp_path_factory.mktemp("coverage"))


def test_the_thesis_interval_under_covers_and_the_honest_one_does_not(fast_runs):
    """10 seeds x 5 rates = 50 intervals, theta from the other 9 seeds. Measured: thesis
    0.38, chi2-effective 0.86, non-overlapping 0.94. The slow test below (500 intervals)
    measures 0.33, 0.95 and 0.95; with 10 seeds theta itself is uncertain by 0.5-1.2 %,
    which lowers every coverage a little, the narrow ones most."""
    _, covered = coverage(fast_runs)
    assert covered["thesis"].mean() <= 0.6
    assert covered["chi2-effective"].mean() >= 0.8
    assert covered["non-overlapping"].mean() >= 0.8
    assert covered["chi2-effective"].mean() - covered["thesis"].mean() >= 0.3


@pytest.mark.slow
def test_coverage_over_a_hundred_seeds(tmp_path):
    """100 seeds x 5 rates = 500 intervals (3 minutes of CPU).

    Measured, by rate 0, 90, 180, 270, 360 deg/s: thesis 0.40 0.32 0.34 0.25 0.32 (0.33
    overall), chi2-effective 0.96 0.92 1.00 0.93 0.96 (0.95), non-overlapping 0.92 0.95 0.98
    0.94 0.95 (0.95). The chi2-effective interval is shortest where the shaker's share of
    the noise output is largest (90 deg/s): that share is narrow-band about the drive and
    decorrelates over the ring's 3 s time constant, longer than the record, while the
    automatic window of the interval's autocorrelation sum stops after a few lags of the
    white probe noise that dominates.
    """
    sigma, covered = coverage(seeded_runs(SLOW_SEEDS, tmp_path))
    by_rate = {name: hits.mean(axis=0).round(3).tolist() for name, hits in covered.items()}
    overall = {name: round(float(hits.mean()), 3) for name, hits in covered.items()}
    print("coverage by rate (0, 90, 180, 270, 360 deg/s):", by_rate, "overall:", overall)
    print("mean sigma_a (m):", sigma.mean(axis=0).tolist())
    assert covered["thesis"].mean() <= 0.45
    assert 0.92 <= covered["chi2-effective"].mean() <= 0.98
    assert 0.92 <= covered["non-overlapping"].mean() <= 0.98
    assert covered["chi2-effective"].mean(axis=0).min() >= 0.85


# -- what the simulated ring does with rate ---------------------------------------------------


def test_at_the_default_settings_sigma_a_is_the_probe_noise_floor_at_every_rate(fast_runs):
    """The thesis's Figure 5.17 falls with rate; the simulated rig's does not.

    With 1 mV probe noise (0.1 um at 10 V/mm) and 1 V RMS of shaker drive, sigma_a is the
    subtraction's floor, sqrt(1 + g) x 0.1 um = 0.132-0.133 um (g = 0.74-0.77, set by each
    rate's sub-sample offset between its two records), plus a shaker share of at most 2 %
    (at 90 deg/s; see the next test). Measured over 100 seeds: 133.8, 134.3, 132.8, 132.9,
    132.6 nm at 0, 90, 180, 270, 360 deg/s, i.e. flat within the honest interval (+-3 %).
    """
    sigma = np.array([run["chi2-effective"]["sigma_a"] for run in fast_runs]).mean(axis=0)
    assert np.all(np.abs(sigma / sigma[0] - 1.0) < 0.04)
    assert np.all((sigma > 1.3e-7) & (sigma < 1.4e-7))


def test_the_shakers_share_is_what_a_control_run_without_noise_lacks(tmp_path):
    """Seed 1 with and without shaker noise: the probe noise is the same (its own random
    streams, the same schedule), so the difference is the shaker's share of sigma_a. Over 20
    seeds it is 0.00, 1.8, 0.28, 0.16, 0.06 % of sigma_a at 0, 90, 180, 270, 360 deg/s: at
    rest the antinode probe barely sees rate noise (it reaches q1 only through q2), with
    rate it does, and less as the vibration falls with rate (next test)."""
    shaken = np.array(_run(simulated_config(seed=1), {}, tmp_path).result.summary["sigma_a"])
    control = _run(simulated_config(seed=1), {"shaker_level": "0"}, tmp_path)
    share = shaken / np.array(control.result.summary["sigma_a"]) - 1.0
    assert abs(share[0]) < 1e-3
    assert np.all((share > -1e-3) & (share < 0.05))


def _quiet_amplitude(outcome, response):
    """RMS x sqrt(2) of the response over each rate's quiet record, m."""
    with RunReader(outcome.run_file) as reader:
        column = reader.channel_names.index(response)
        return np.array(
            [
                math.sqrt(2.0) * s.data(reader)[:, column].std()
                for s in read_segments(reader, "quiet")
            ]
        )


def test_without_probe_noise_the_shakers_share_falls_with_rate_by_detuning(tmp_path):
    """Probe noise off, the node probe, seeds 1-3, 1 V RMS of shaker drive.

    At the fixed 10.4 Hz drive the noise output at 360 deg/s is a small fraction of that at
    rest (measured 5.1 against 47 nm: the thesis's direction), but driven at its own
    resonance at 360 deg/s the ring shows it again (27 nm): the fall is the drive's
    detuning. The first natural frequency falls to 9.62 Hz at 360 deg/s, the half-power
    band is 0.1 Hz wide, the ring vibrates 15 times less (7.0 against 108 um), and the rate
    noise, which acts on the ring through its vibration (Coriolis and centrifugal terms),
    shows less. Relative to the vibration amplitude the noise output rises with rate at the
    fixed drive (4.3e-4 at rest, 7.2e-4 at 360 deg/s) and falls by about a quarter at the
    tuned drive (3.3e-4): no marked "more efficient damping of fluctuation" at high rate.
    The node's noise at rest varies much from seed to seed (27 to 190 nm): its mode is
    degenerate with the drive and the noise builds up over the ring's 3 s time constant,
    longer than the 2 s record.
    """
    config = simulated_config(probe_noise=0)
    with build_rig(config) as rig:
        tuned = rig.world.truth(math.radians(360.0)).drive_resonance_hz
    fixed, resonant, relative = [], [], []
    for seed in (1, 2, 3):
        seeded = simulated_config(probe_noise=0, seed=seed)
        at_10_4 = _run(seeded, {"rates": "0,360", "response": "node"}, tmp_path)
        at_tuned = _run(
            seeded, {"rates": "360", "response": "node", "drive_frequency": tuned}, tmp_path
        )
        fixed.append(at_10_4.result.summary["sigma_a"])
        resonant.append(at_tuned.result.summary["sigma_a"][0])
        amplitude = np.hypot(
            _quiet_amplitude(at_10_4, "node"), _quiet_amplitude(at_10_4, "antinode")
        )
        relative.append(np.array(fixed[-1]) / amplitude)
    rest, spun = np.mean(fixed, axis=0)
    assert spun < 0.25 * rest  # the decrease at the fixed drive frequency ...
    assert np.mean(resonant) > 3.0 * spun  # ... is the detuning
    ratio_rest, ratio_spun = np.mean(relative, axis=0)
    assert 0.25 < ratio_spun / ratio_rest < 4.0
