"""The ``labgyro`` command: versions, the model table, and the error conventions."""

import json
import math
import subprocess
import sys
from importlib import metadata
from pathlib import Path

import pytest

from labgyro import cli
from labgyro.errors import NumericalError
from labgyro.ring import (
    mismatch_mass_matrix,
    modal_system,
    natural_frequencies,
    preset,
    ring_constants,
)

REPOSITORY = Path(__file__).resolve().parents[1]
CONSOLE_SCRIPT = Path(sys.executable).with_name("labgyro")


def run_labgyro(*arguments):
    """Run the installed console script, as a user would."""
    assert CONSOLE_SCRIPT.exists(), "install the project: pip install -e '.[test]'"
    return subprocess.run(
        [str(CONSOLE_SCRIPT), *arguments], capture_output=True, text=True, timeout=60
    )


def test_version_reports_the_four_packages_of_this_distribution():
    result = run_labgyro("--version")
    assert result.returncode == 0, result.stderr
    lines = result.stdout.splitlines()
    assert [line.split()[0] for line in lines] == list(cli.PACKAGES)
    for line, package in zip(lines, cli.PACKAGES, strict=True):
        _, version, location = line.split(maxsplit=2)
        assert version == metadata.version("labgyro")
        assert Path(location.strip("()")) == REPOSITORY / package


def test_model_json_has_the_documented_keys_and_the_models_numbers():
    result = run_labgyro(
        "model", "--preset", "mems", "--rates", "0,2pi", "--mismatches", "0,1e-2", "--json"
    )
    assert result.returncode == 0, result.stderr
    document = json.loads(result.stdout)
    assert {"preset", "gamma", "kappa1", "kappa2", "rows"} <= document.keys()
    assert document["preset"] == "mems"
    constants = ring_constants(preset("mems"))
    assert document["gamma"] == constants.gamma
    pairs = [(row["rate_rad_s"], row["mismatch"]) for row in document["rows"]]
    assert pairs == [(0.0, 0.0), (2 * math.pi, 0.0), (0.0, 0.01), (2 * math.pi, 0.01)]
    for row in document["rows"]:
        assert {"rate_rad_s", "mismatch", "omega1_rad_s", "omega2_rad_s"} <= row.keys()
        system = modal_system(
            constants, rate=row["rate_rad_s"], mass_matrix=mismatch_mass_matrix(row["mismatch"])
        )
        assert (row["omega1_rad_s"], row["omega2_rad_s"]) == tuple(natural_frequencies(system))
    # Table 4.3's relative change at dm = 1e-2 (relative to the uniform stationary ring).
    assert document["rows"][3]["omega1_change_percent"] == pytest.approx(-0.4963, abs=1e-4)


def test_model_accepts_units_and_a_point_mass_on_the_calibrated_macro_ring(capsys):
    status = cli.main(
        [
            "model",
            "--preset",
            "macro",
            "--calibrate-to",
            "10.4Hz",
            "--rates",
            "0,360deg/s",
            "--point-mass",
            "2.5%",
            "--angles",
            "0deg,45deg",
            "--json",
        ]
    )
    assert status == 0
    document = json.loads(capsys.readouterr().out)
    assert document["stationary_frequency_rad_s"] == pytest.approx(2 * math.pi * 10.4)
    point_rows = [row for row in document["rows"] if row["mismatch"] is None]
    assert [(row["rate_rad_s"], row["point_mass_angle_rad"]) for row in point_rows] == [
        (0.0, 0.0),
        (2 * math.pi, 0.0),
        (0.0, math.pi / 4),
        (2 * math.pi, math.pi / 4),
    ]
    anti_node, node = point_rows[0], point_rows[2]
    assert anti_node["drive_resonance_rad_s"] < node["drive_resonance_rad_s"]


def test_model_prints_a_readable_table_by_default():
    result = run_labgyro("model", "--preset", "macro")
    assert result.returncode == 0, result.stderr
    assert "Ring 'macro'" in result.stdout and "7.52" in result.stdout
    assert len(result.stdout.splitlines()) >= 3 + 3  # header lines and one row per rate


@pytest.mark.parametrize(
    "arguments, named",
    [
        (["model", "--preset", "nano"], "'nano'"),
        (["model", "--rates", "3furlong"], "'furlong'"),
        (["model", "--mismatches=-1"], "dm = -1.0"),
        (["model", "--mismatches", "0,nan"], "'nan'"),
        (["model", "--point-mass", "-0.1"], "-0.1"),
        (["model", "--point-mass", "0.1", "--damping-ratio", "-0.5"], "-0.5"),
        (["model", "--preset", "macro", "--calibrate-to", "5Hz"], "5 Hz"),
        (["model", "--calibrate-to", "10.4furlongs"], "furlongs"),
        (["model", "--kappa2-form", "textbook"], "'textbook'"),
        (["no-such-command"], "'no-such-command'"),
        ([], "required"),
    ],
)
def test_bad_input_is_one_line_on_stderr_and_exit_status_2(arguments, named):
    result = run_labgyro(*arguments)
    assert result.returncode == 2
    assert result.stdout == ""
    assert len(result.stderr.splitlines()) == 1, result.stderr
    assert named in result.stderr
    assert "Traceback" not in result.stderr


def test_a_failed_run_is_one_line_and_exit_status_1(monkeypatch, capsys):
    def broken(system):
        raise NumericalError("the two routes disagree")

    monkeypatch.setattr("labgyro.commands.model.natural_frequencies", broken)
    assert cli.main(["model"]) == 1
    captured = capsys.readouterr()
    assert captured.out == ""
    assert captured.err.strip() == (
        "labgyro model: failed: NumericalError: the two routes disagree"
    )


def test_python_dash_m_labgyro_runs_the_same_command():
    result = subprocess.run(
        [sys.executable, "-m", "labgyro", "model", "--json"], capture_output=True, text=True
    )
    assert result.returncode == 0, result.stderr
    assert json.loads(result.stdout)["preset"] == "mems"
