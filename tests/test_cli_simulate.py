"""``labgyro simulate`` and ``labgyro bench``: files written and read back, errors, Ctrl-C."""

import json
import math
import os
import signal

import numpy as np
import pytest

from labgyro import cli
from labgyro.ring import preset, ring_constants
from labgyro.stochastic import RingSDE, ThesisRamp, simulate
from labgyro.storage.simulations import read_simulation

FAST = ["--steps", "30000", "--zeta", "0.05", "--mu0", "150"]


def run_json(capsys, *arguments):
    assert cli.main(["simulate", *arguments, "--json"]) == 0
    return json.loads(capsys.readouterr().out)


def test_simulate_writes_a_file_and_a_plot_that_match_the_report(tmp_path, capsys):
    document = run_json(capsys, *FAST, "--out", str(tmp_path), "--seed", "4")
    assert [row["scheme"] for row in document["results"]] == ["euler", "milstein", "exponential"]
    content = read_simulation(document["file"])
    assert content["parameters"]["seed"] == 4
    for row in document["results"]:
        group = content[row["scheme"]]
        assert group["attrs"]["dt_s"] == row["dt_s"] == pytest.approx(0.009 / 30000)
        assert row["diverged_at_s"] is None
        # the growth rate, refitted from the stored energy norm after the 5 ms ramp
        after = group["time"] >= 0.005
        slope = np.polyfit(group["time"][after], np.log(group["energy_norm"][0, 0, after]), 1)[0]
        assert row["growth_rate_1_s"] == pytest.approx(slope, rel=1e-9)
        assert group["states"].shape[-1] == 4
    # the file holds the same path the library computes from the same seed
    sde = RingSDE(ring_constants(preset("mems")), "ito", 0.05, 150.0, profile=ThesisRamp())
    again = simulate(sde, scheme="milstein", duration=0.009, steps=30000, seed=4, keep="summary")
    np.testing.assert_array_equal(content["milstein"]["final_state"], again.final_state)
    with open(document["plot"], "rb") as plot:
        png = plot.read()
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 20_000


def test_explicit_schemes_diverge_at_a_coarse_step_and_say_when(tmp_path, capsys):
    """w0 dt = 1.1: Euler and Milstein grow by about 50 % a step; the exponential scheme cannot."""
    document = run_json(capsys, "--steps", "1500", "--out", str(tmp_path))
    rows = {row["scheme"]: row for row in document["results"]}
    for scheme in ["euler", "milstein"]:
        assert 0 < rows[scheme]["diverged_at_s"] < 0.009
        assert rows[scheme]["growth_rate_1_s"] is None
    assert rows["exponential"]["diverged_at_s"] is None
    assert math.isfinite(rows["exponential"]["growth_rate_1_s"])


def test_noiseless_exponential_run_decays_at_minus_zeta_w0(tmp_path, capsys):
    document = run_json(
        capsys,
        "--steps",
        "3000",
        "--zeta",
        "0.05",
        "--mu0",
        "0",
        "--scheme",
        "exponential",
        "--out",
        str(tmp_path),
    )
    (row,) = document["results"]
    assert row["growth_rate_1_s"] == pytest.approx(
        document["noiseless_exact_growth_rate_1_s"], rel=1e-3
    )


def test_a_new_run_never_overwrites_an_earlier_one(tmp_path, capsys):
    first = run_json(capsys, *FAST, "--scheme", "euler", "--out", str(tmp_path))
    second = run_json(capsys, *FAST, "--scheme", "euler", "--out", str(tmp_path))
    assert first["file"] != second["file"]
    assert sorted(p.name for p in tmp_path.glob("*.h5")) == sorted(
        os.path.basename(d["file"]) for d in (first, second)
    )


def test_ctrl_c_keeps_the_steps_done_and_exits_1(tmp_path, capsys, monkeypatch):
    from labgyro.commands import simulate as command

    real = command.integrate

    def interrupt_midway(*args, progress, **kwargs):
        def progress_then_interrupt(done, total):
            progress(done, total)
            if done >= 1024:
                os.kill(os.getpid(), signal.SIGINT)

        return real(*args, progress=progress_then_interrupt, **kwargs)

    monkeypatch.setattr(command, "integrate", interrupt_midway)
    status = cli.main(["simulate", "--steps", "20000", "--out", str(tmp_path)])
    captured = capsys.readouterr()
    assert status == 1
    message = captured.err.strip()
    assert message.startswith("labgyro simulate: interrupted after ")
    (saved,) = tmp_path.glob("*.h5")
    assert str(saved) in message
    content = read_simulation(saved)
    assert list(content) == ["attrs", "parameters", "euler"]
    done = content["euler"]["attrs"]["completed_steps"]
    assert 1024 <= done < 20000
    assert math.isclose(content["euler"]["time"][-1], done * 0.009 / 20000, rel_tol=0.05)


@pytest.mark.parametrize(
    "arguments, named",
    [
        (["--steps", "0"], "steps 0"),
        (["--steps", "10"], "rate ramp"),
        (["--zeta", "-0.1"], "-0.1"),
        (["--mu0", "-5"], "-5.0"),
        (["--mu0", "nan"], "nan"),
        (["--duration", "0"], "duration 0.0 s"),
        (["--duration", "9 furlongs"], "furlongs"),
        (["--scheme", "rk4"], "'rk4'"),
        (["--interpretation", "physical"], "'physical'"),
        (["--paths", "0"], "paths 0"),
    ],
)
def test_bad_simulate_input_is_one_line_and_exit_2_with_no_file(arguments, named, tmp_path, capsys):
    status = cli.main(["simulate", *arguments, "--out", str(tmp_path / "out")])
    captured = capsys.readouterr()
    assert status == 2
    assert captured.out == ""
    assert len(captured.err.strip().splitlines()) == 1 and named in captured.err
    assert not (tmp_path / "out").exists() or not any((tmp_path / "out").iterdir())


def test_file_names_sort_in_the_order_the_files_were_made(tmp_path):
    from labgyro.storage.naming import new_file

    made = [new_file(tmp_path, "run") for _ in range(12)]
    assert sorted(made) == made and len(set(made)) == 12
    assert all(path.stat().st_size == 0 for path in made)
