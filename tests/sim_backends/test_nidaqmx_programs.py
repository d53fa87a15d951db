"""Programs written from nidaqmx-python's documentation, run unchanged by ``labgyro sim run``.

Each program in ``nidaqmx_programs/`` (finite, continuous with stream readers, callbacks,
analog output) is an ordinary nidaqmx script: ``import nidaqmx`` is the real package,
and ``labgyro sim run`` (a subprocess, as a user starts it) points its driver at the
simulated card and serves the rate table and generator. Each program counts the
operations it tries and those that fail (``tally.py``) and reports what it measured; the
truth here is what the documentation says (shapes, defaults, error codes, checked in the
program), the DS345's own commands the programs send (the signal on the excitation
reference), and the model's natural frequency for the ring (``World.truth``), not our
simulator's code. The counts are in manuals/simulators.md. Real time: each takes a few
seconds of acquisitions plus the start of two Python processes.
"""

import json
import math
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from labgyro.instruments.ni_daq import physical_channels
from labgyro.rig import world_settings
from labgyro.rig_config import load_rig_config
from sim_backends.world import World

PROGRAMS = Path(__file__).parent / "nidaqmx_programs"
REPOSITORY = Path(__file__).resolve().parents[2]
RING = REPOSITORY / "manuals" / "examples" / "nidaqmx_ring.py"


def sim_run(program: Path, *extra: str) -> subprocess.CompletedProcess:
    """``labgyro sim run [extra] -- python PROGRAM``, as a user types it."""
    command = [sys.executable, "-m", "labgyro", "sim", "run", *extra, "--", "python", str(program)]
    return subprocess.run(command, capture_output=True, text=True, timeout=120, check=False)


def report(name: str) -> dict:
    """Run ``nidaqmx_programs/NAME.py``; its report (it must exit 0 and fail nothing)."""
    finished = sim_run(PROGRAMS / f"{name}.py")
    assert finished.returncode == 0, finished.stderr[-3000:]
    document = json.loads(finished.stdout.strip().splitlines()[-1])
    assert document["failed"] == [], document["failed"]
    return document


def sine_fit(
    values: list[float], rate_hz: float, frequency_hz: float
) -> tuple[float, float, float]:
    """Amplitude, offset and RMS residual of the least-squares sine of ``frequency_hz``."""
    y = np.asarray(values)
    t = np.arange(y.size) / rate_hz
    basis = np.column_stack(
        [
            np.sin(2 * np.pi * frequency_hz * t),
            np.cos(2 * np.pi * frequency_hz * t),
            np.ones_like(t),
        ]
    )
    (s, c, offset), *_ = np.linalg.lstsq(basis, y, rcond=None)
    residual = float(np.sqrt(np.mean((basis @ [s, c, offset] - y) ** 2)))
    return math.hypot(s, c), float(offset), residual


def test_a_finite_acquisition_from_the_documentation():
    document = report("finite_acquisition")
    measured = document["measured"]
    assert document["tried"] == 20
    # FREQ 7, AMPL 2.0VP, OFFS 0.5 sent to the DS345: 1 V amplitude on 0.5 V, at 7 Hz
    amplitude, offset, residual = sine_fit(measured["excitation"], 1000.0, 7.0)
    assert (amplitude, offset) == (pytest.approx(1.0, abs=1e-6), pytest.approx(0.5, abs=1e-6))
    assert residual < 1e-6
    low, high = measured["clipped"]  # the +-0.5 V range of a signal from -0.5 V to 1.5 V
    assert high == 0.5 and -0.5 <= low < 0.0
    config = load_rig_config()
    assert measured["devices"] == ["Dev1"] and measured["is_simulated"] is True
    wired = [physical for physical, _ in physical_channels(config)]
    assert measured["ai_physical_chans"][: len(wired)] == wired
    assert "Dev1/_ao0_vs_aognd" in measured["ai_physical_chans"]
    assert set(measured["ai_term_cfgs"]) == set(config.simulation.daq.terminal_configurations)
    assert measured["driver_version"] == [24, 3, 0]


def test_a_continuous_acquisition_with_stream_readers():
    document = report("continuous_reader")
    assert document["tried"] == 11
    # ten consecutive reads of 100 samples are one gap-free 11 Hz sine of 2 V amplitude
    amplitude, offset, residual = sine_fit(document["measured"]["excitation"], 1000.0, 11.0)
    assert amplitude == pytest.approx(2.0, abs=1e-6) and abs(offset) < 1e-6
    assert residual < 1e-6


def test_a_callback_driven_acquisition():
    document = report("every_n_callback")
    measured = document["measured"]
    assert document["tried"] == 5
    assert measured["events"] >= 5 and measured["number_of_samples"] == 100
    assert measured["event_type"] == 1 and measured["done_status"] == 0  # ACQUIRED_INTO_BUFFER
    excitation = measured["excitation"]
    assert len(excitation) == 100 * measured["events"]
    amplitude, _, residual = sine_fit(excitation, 1000.0, 5.0)  # gap-free across callbacks
    assert amplitude == pytest.approx(0.5, abs=1e-6) and residual < 1e-6


def test_an_analog_output_waveform_read_back_inside_the_card():
    document = report("ao_waveform")
    measured = document["measured"]
    assert document["tried"] == 11
    assert measured["held"] == [5.5] * 20  # the last of the README's five values
    sine = np.asarray(measured["sine"])
    spectrum = np.abs(np.fft.rfft(sine))
    assert np.fft.rfftfreq(sine.size, 1e-3)[spectrum.argmax()] == pytest.approx(10.0)
    amplitude, offset, residual = sine_fit(sine, 1000.0, 10.0)
    assert amplitude == pytest.approx(1.0, abs=1e-9) and abs(offset) < 1e-9
    assert residual < 1e-9
    after_stop = np.asarray(measured["after_stop"])
    assert np.ptp(after_stop) == 0.0 and abs(after_stop[0]) <= 1.0  # held where it stopped
    assert measured["after_ramp"] == [3.0] * 20  # a finite ramp ends on its last value
    assert measured["one_sample"] == [-0.75] * 20


def test_the_manuals_nidaqmx_script_reads_the_rings_natural_frequency_on_the_antinode():
    finished = sim_run(RING)
    assert finished.returncode == 0, finished.stderr[-3000:]
    found = re.search(r"Dev1/ai0: 3000 samples, ring-down at ([\d.]+) Hz", finished.stdout)
    assert found, finished.stdout
    config = load_rig_config()
    antinode = dict((name.name, physical) for physical, name in physical_channels(config))
    assert antinode["antinode"] == "Dev1/ai0"  # the default rig file's wiring
    truth = World(world_settings(config)).truth()
    low, high = truth.natural_frequencies_hz
    assert float(found.group(1)) == pytest.approx(low, abs=0.05)
    assert high == pytest.approx(low, abs=0.01)  # no mass anomaly: one frequency


def test_sim_run_passes_the_links_and_the_exit_status(tmp_path):
    program = tmp_path / "status.py"
    program.write_text(
        "import os, sys\n"
        "print(os.environ['LABGYRO_SIM_RATE_TABLE'], os.environ['LABGYRO_SIM_GENERATOR'])\n"
        "sys.exit(7)\n",
        encoding="utf-8",
    )
    finished = sim_run(program, "--tcp", "0")
    assert finished.returncode == 7
    table, generator = finished.stdout.split()
    printed = dict(line.split(" ", 1) for line in finished.stderr.splitlines()[:2])
    assert printed == {"rate_table": table, "generator": generator}
    assert table.startswith("socket://127.0.0.1:")
