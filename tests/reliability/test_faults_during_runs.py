"""Faults during runs of every protocol (issue 11, item 1), judged against the simulated world.

After each fault: the run file opens and holds every sample acquired before the fault
(counted against the blocks the protocol received, and the samples the simulated DAQ
took from the world), its status tells what happened, the table received STO (or the
failure to send it is raised as a SafeStateError naming the table), the generator is at
its minimum and the shaker off, and the error names the instrument and the remedy.

The default run covers every fault kind on two protocols; ``-m slow`` runs the whole
matrix (every kind x every protocol), which is also ``python -m tests.reliability.matrix``.
"""

import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from drivers.interfaces import SafeStateError
from labgyro.rig import build_rig
from labgyro.storage.reader import RunReader
from labgyro.storage.schema import RunStatus
from protocols.base import run_protocol
from protocols.registry import PROTOCOLS
from protocols.session import RunControl
from tests.reliability import killed_run
from tests.reliability.matrix import (
    DISK_FAULTS,
    FAULTS,
    GENERATOR,
    TABLE,
    blocks_of,
    fault_config,
    quick,
    run_case,
    summary,
    world_safety,
)

ROOT = Path(__file__).resolve().parents[2]

#: The default run: every fault kind on the protocol the fault hits first.
DEFAULT_CASES = [
    (kind, protocol)
    for kind in FAULTS
    for protocol in (
        ("frequency-sweep", "rate-linearity")
        if FAULTS[kind].where != "sweep"
        else ("frequency-sweep", "noise-sigma")
    )
]
SLOW_CASES = [
    (kind, protocol)
    for kind in FAULTS
    for protocol in sorted(PROTOCOLS)
    if (kind, protocol) not in DEFAULT_CASES
]


def _check(case) -> None:
    """The common checks (matrix._judge), then the important ones again, spelled out."""
    assert not case.problems, "\n".join(case.problems)
    if not case.injected:
        return
    fault = FAULTS[case.fault]
    assert case.status is fault.status
    assert case.in_file == case.expected_in_file
    if case.fault not in DISK_FAULTS:  # one block more: the one read as the acquisition
        assert case.produced == case.delivered + 100  # stopped, or the one an overflow lost
    for instrument in fault.reaches:
        assert case.safety[instrument], f"the {instrument} is not safe"
    if fault.unsafe == "table":
        assert TABLE in str(case.unsafe_error) and "emergency brake" in str(case.unsafe_error)
    if fault.unsafe == "generator":
        assert GENERATOR in str(case.unsafe_error) and "by hand" in str(case.unsafe_error)


@pytest.mark.parametrize(("kind", "protocol"), DEFAULT_CASES)
def test_a_fault_during_a_run_keeps_the_data_and_leaves_the_rig_safe(tmp_path, kind, protocol):
    case = run_case(protocol, kind, tmp_path)
    assert case.injected, f"{kind} never came during {protocol}"
    _check(case)


@pytest.mark.slow
@pytest.mark.parametrize(("kind", "protocol"), SLOW_CASES)
def test_every_protocol_under_every_fault(tmp_path, kind, protocol):
    _check(run_case(protocol, kind, tmp_path))


def test_a_dropped_table_link_is_raised_naming_the_table_and_the_rest_is_made_safe(tmp_path):
    case = run_case("frequency-sweep", "table link dropped mid-JOG", tmp_path)
    assert isinstance(case.raised, SafeStateError)
    message = str(case.raised)
    assert "NOT EVERY INSTRUMENT REACHED ITS SAFE STATE" in message
    assert TABLE in message and "THE TABLE MAY STILL BE MOVING" in message
    assert "holds the data so far" in " ".join(getattr(case.raised, "__notes__", []))
    assert case.status is RunStatus.FAILED and TABLE in case.reason
    # the STO could not reach the simulated table: it still jogs, and that is reported
    assert case.safety == {"table": False, "generator": True, "shaker": True, "daq": True}


def test_a_stalled_generator_still_gets_every_safe_setting(tmp_path):
    """The DS345's safe state sends all three settings even when each reply is lost."""
    case = run_case("frequency-sweep", "generator stalled mid-sweep", tmp_path)
    assert case.injected and case.safety["generator"], case.problems
    assert "MENA 0:" in str(case.unsafe_error) and "AMPL minimum:" in str(case.unsafe_error)


def test_probe_saturation_is_named_in_the_run_status_and_file(tmp_path):
    case = run_case("frequency-sweep", "probe saturation", tmp_path)
    assert case.status is RunStatus.COMPLETE and not case.problems, case.problems
    with RunReader(case.run_file) as run:
        assert run.reason == case.reason and "input range" in run.reason
        block, counted = run.samples(), {}
        for name in ("antinode", "node"):
            column = block.channels.index(name)
            probe = run.channels[column]
            volts = block.data[:, column] * probe.sensitivity + probe.offset
            counted[name] = int(np.count_nonzero(volts >= probe.input_range * (1 - 1e-9)))
        first = [e for e in run.events() if "V input range from sample" in e.command]
    for name, count in counted.items():
        assert 0 < count < case.in_file and f"{name} {count} of {case.in_file}" in case.reason
    assert len(first) == 2


def test_the_summary_counts_what_the_cases_found(tmp_path):
    cases = [
        run_case("rate-linearity", "DAQ buffer overflow", tmp_path / "a"),
        run_case("stability-study", "DAQ buffer overflow", tmp_path / "b"),
    ]
    text = summary(cases)
    assert "| faults injected | 1 (1 kinds x 1 protocols; 1 cells" in text
    assert "| samples lost (target 0) | 0 of" in text and "100 % (1 of 1)" in text


# -- an abort at a point hypothesis chooses ------------------------------------------------


@pytest.mark.parametrize("name", ["frequency-sweep", "rate-output"])
@settings(
    max_examples=6, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(fraction=st.floats(min_value=0.0, max_value=1.0))
def test_an_abort_at_any_point_keeps_every_sample_and_the_rig_safe(
    tmp_path_factory, name, fraction
):
    after = 1 + round(fraction * (blocks_of(name) - 1))
    control = RunControl()
    seen = {"blocks": 0, "samples": 0}

    def on_block(block) -> None:
        seen["blocks"] += 1
        seen["samples"] += block.n_samples
        if seen["blocks"] == after:
            control.abort("abort chosen by hypothesis")

    control.on_block = on_block
    folder = tmp_path_factory.mktemp("abort")
    with build_rig(fault_config()) as rig:
        released_at = []
        open_horizon = rig.horizon.open

        def release() -> None:
            released_at.append(rig.world.sample_index)
            open_horizon()

        rig.horizon.open = release
        outcome = run_protocol(PROTOCOLS[name], rig, quick(name), directory=folder, control=control)
        safety = world_safety(rig)
        produced = rig.world.sample_index
    assert outcome.status is RunStatus.ABORTED, outcome.reason
    assert all(safety.values()), safety
    # The NI driver's thread may read ahead of the pump up to the demanded sample (the
    # pump waits for the run writer on virtual time); what the stop bounds is the world
    # after it: the released horizon lets the card run at its own pace (a block per
    # POLL_S) until its reader has stopped, one block when the stop is prompt, two or
    # three when the machine is slow to schedule it.
    assert seen["samples"] + 100 <= produced
    assert produced - released_at[0] <= 300
    with RunReader(outcome.run_file) as reader:
        assert reader.status is RunStatus.ABORTED
        assert reader.reason.startswith("abort chosen by hypothesis")
        assert reader.n_samples == seen["samples"]
        table = [e.command for e in reader.events() if e.instrument.startswith("Aero")]
        assert table[-1] == "STO\r"


# -- the acquisition process killed --------------------------------------------------------


def test_a_run_killed_by_sigkill_leaves_every_flushed_sample_readable(tmp_path):
    environment = dict(os.environ, PYTHONPATH=str(ROOT))
    process = subprocess.Popen(
        [sys.executable, str(Path(killed_run.__file__)), str(tmp_path), "150"],
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        text=True,
        cwd=ROOT,
        env=environment,
    )
    with killed_run.sigkilled(process):
        line = process.stdout.readline().strip()
        assert line.startswith("acquired "), line
        acquired = int(line.removeprefix("acquired "))
        (path,) = tmp_path.glob("*.h5")
        deadline = time.monotonic() + 10.0
        with RunReader(path) as live:  # read while the other process writes (SWMR)
            while live.n_samples < acquired and time.monotonic() < deadline:
                time.sleep(0.02)
                live.refresh()
            assert live.n_samples == acquired
    with RunReader(path) as reader:
        assert reader.status is RunStatus.RUNNING and not reader.completed
        assert reader.n_samples == acquired
        assert "did not complete" in reader.status_text()
        assert any(e.command.startswith("JOG") for e in reader.events())
