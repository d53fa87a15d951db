"""``labgyro stability``: the map in JSON, its files read back, and the error conventions."""

import json
import math

import h5py
import numpy as np
import pytest

from labgyro import cli
from labgyro.ring import preset, ring_constants


def run_json(capsys, *arguments):
    status = cli.main(["stability", *arguments, "--json"])
    captured = capsys.readouterr()
    assert status == 0, captured.err
    return json.loads(captured.out)


def test_exact_map_json_matches_the_file_and_the_closed_form(tmp_path, capsys):
    document = run_json(
        capsys, "--zeta", "0.03,0.08,0.13", "--executor", "serial", "--out", str(tmp_path)
    )
    assert document["criterion"] == "exact-ms" and document["interpretation"] == "ito"
    thresholds = document["thresholds"]
    assert [t["zeta"] for t in thresholds] == [0.03, 0.08, 0.13]
    constants = ring_constants(preset("mems"))
    for row in thresholds:
        assert {"zeta", "mu0", "mu"} <= row.keys()
        balance = math.sqrt(row["zeta"] * constants.stationary_frequency) / constants.gamma
        assert row["mu0"] == pytest.approx(balance, rel=2e-3)
    with h5py.File(document["file"], "r") as file:
        assert file.attrs["schema"] == "labgyro.stability"
        stored = file["maps/exact-ms/mu0"][()]
        assert file["maps/exact-ms/mu0"].attrs["units"] == "rad/sqrt(s)"
    np.testing.assert_array_equal(stored, [t["mu0"] for t in thresholds])
    with open(document["plot"], "rb") as plot:
        assert plot.read(8) == b"\x89PNG\r\n\x1a\n"


def test_several_criteria_give_one_map_each(tmp_path, capsys):
    document = run_json(
        capsys,
        "--zeta",
        "0.03",
        "--criterion",
        "exact-ms,scheme-ms",
        "--executor",
        "serial",
        "--out",
        str(tmp_path),
    )
    (exact,), (scheme,) = (m["thresholds"] for m in document["maps"])
    assert [m["criterion"] for m in document["maps"]] == ["exact-ms", "scheme-ms"]
    assert 83.0 < scheme["mu0"] < 87.0 < exact["mu0"]  # Table 4.1 brackets the thesis's scheme


def test_stratonovich_map_reports_no_threshold_as_null(tmp_path, capsys):
    document = run_json(
        capsys,
        "--zeta",
        "0.05",
        "--interpretation",
        "stratonovich",
        "--executor",
        "serial",
        "--out",
        str(tmp_path),
    )
    (row,) = document["thresholds"]
    assert row["mu0"] is None and row["searched_to"] > 1e4


@pytest.mark.parametrize(
    "arguments, named",
    [
        (["--zeta", ""], "comma-separated"),
        (["--zeta", "0.05,-0.01"], "-0.01"),
        (["--zeta", "0"], "not stable even without noise"),
        (["--criterion", "bisection"], "'bisection'"),
        (["--executor", "cloud"], "'cloud'"),
        (["--executor", "dask"], "--scheduler"),
        (["--mismatch=-1"], "dm = -1.0"),
        (["--dt", "0"], "time step 0.0"),
    ],
)
def test_bad_stability_input_is_one_line_and_exit_2(arguments, named, tmp_path, capsys):
    base = ["stability", "--zeta", "0.05", "--criterion", "exact-ms,scheme-ms"]
    status = cli.main([*base, *arguments, "--out", str(tmp_path)])  # a later option wins
    captured = capsys.readouterr()
    assert status == 2, captured.err
    assert captured.out == ""
    assert len(captured.err.strip().splitlines()) == 1 and named in captured.err
