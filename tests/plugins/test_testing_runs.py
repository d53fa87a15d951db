"""labgyro's pytest plugin: the run, faults and wire fixtures, on labgyro's own rig.

A run is judged against ``labgyro run --json`` of the same protocol on the same rig file
(a separate process) and against its run file; a fault against the simulated world and
the samples kept; the wire against the DS345's manual forms and against what the
drivers themselves recorded on their side of the link.
"""

import json
import math
import subprocess
import sys

import pytest

from labgyro.storage.schema import Event
from labgyro.wrappers import unwrapped

pytest_plugins = ["pytester"]

#: A short frequency sweep (about 25 s of rig time).
SWEEP = {"rates": "0", "sweep_time": "20", "tail": "2", "settle": "1"}
#: A short rate-linearity run: the table jogs to three rates.
JOGS = {"rates": "0,50,100", "settle": "1", "record": "1"}
#: The DS345 acknowledges a setting with its event status byte (0: no error), as the
#: drivers ask for it after each one (manual: *ESR?).
ACCEPTED = (b"*ESR?\n", b"0\r")


def test_run_gives_the_status_and_results_labgyro_run_json_prints(run, tmp_path):
    stored = run("frequency-sweep", **SWEEP)
    arguments = [f"--param={name}={value}" for name, value in SWEEP.items()]
    printed = subprocess.run(
        [sys.executable, "-m", "labgyro", "run", "frequency-sweep", *arguments, "--json"],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        check=True,
    )
    report = json.loads(printed.stdout)
    assert stored.status == report["status"] == "complete"
    assert _same(stored.results, report["results"])
    assert stored.results["natural_frequency_hz"][0] == pytest.approx(10.4, abs=0.02)


def _same(ours, theirs) -> bool:
    """The same mapping: the same keys and texts, numbers to 1e-6. Two runs of one seed
    differ in their samples' last digits (seen: from 10.7 s into this sweep, by 7e-18 m at
    most), and a fit's finite-difference standard errors carry that to about 1e-7."""
    if isinstance(ours, dict) and isinstance(theirs, dict):
        return ours.keys() == theirs.keys() and all(_same(ours[k], theirs[k]) for k in ours)
    if isinstance(ours, list) and isinstance(theirs, list):
        return len(ours) == len(theirs) and all(map(_same, ours, theirs))
    if isinstance(ours, float) and isinstance(theirs, float):
        return ours == pytest.approx(theirs, rel=1e-6, abs=1e-300)
    return type(ours) is type(theirs) and ours == theirs


def test_a_run_file_reads_back_its_segments_events_and_samples(run):
    stored = run("frequency-sweep", dict(SWEEP))
    acquired = stored.outcome.acquisition.samples
    assert stored.reader.n_samples == stored.samples().data.shape[0] == acquired
    (sweep,) = stored.segments("sweep")
    assert sweep.tags["rate"] == 0.0 and sweep.tags["start_hz"] < 10.4 < sweep.tags["stop_hz"]
    assert stored.segment_samples(sweep).data.shape[0] == sweep.stop - sweep.start > 0
    generator = stored.events("SRS DS345")
    assert generator and all(e.instrument.startswith("SRS DS345") for e in generator)
    assert any(e.command.startswith("*TRG") for e in generator)


def test_an_unknown_protocol_or_parameter_fails_in_one_line_naming_the_known_ones(pytester):
    pytester.makepyfile(
        """
        def test_unknown_protocol(run):
            run("frequency-swep")

        def test_unknown_parameter(run):
            run("frequency-sweep", rate="0")
        """
    )
    recorder = pytester.inline_run()
    failed = [
        str(r.longrepr).strip()
        for r in recorder.getreports("pytest_runtest_logreport")
        if r.failed
    ]
    assert len(failed) == 2 and all("\n" not in message for message in failed), failed
    protocol, parameter = failed
    assert "unknown protocol 'frequency-swep'; known: " in protocol
    assert "frequency-sweep" in protocol.split("known: ")[1]
    assert "protocol frequency-sweep has no parameter 'rate'; its parameters: " in parameter
    assert "rates" in parameter.split("its parameters: ")[1]


def test_a_refused_plan_is_raised_as_labgyro_run_reports_it(run):
    from protocols.base import PlanError

    with pytest.raises(PlanError, match="exceeds the rig's limit"):
        run("frequency-sweep", SWEEP, amplitude="8V")


def test_an_overflow_at_a_rig_time_fails_the_run_with_every_sample_before_it_kept(
    run, faults, sim_rig
):
    faults.overflow(at=5.0)
    stored = run("frequency-sweep", **SWEEP)
    (injected,) = faults.injected
    assert 5.0 <= injected.at <= 5.0 + 0.1  # at the first block past 5 s (blocks of 0.1 s)
    assert stored.status == "failed" and "-200279" in stored.reason
    assert stored.results == {}
    in_file = stored.reader.n_samples
    assert in_file == stored.outcome.acquisition.samples
    assert abs(in_file - round(injected.at * sim_rig.config.daq.rate)) <= 100


def test_a_garbled_table_mid_run_fails_the_run_and_the_rig_stops_safe(run, faults, sim_rig):
    faults.garble("table", at=3.0)
    stored = run("rate-linearity", **JOGS)
    assert [(i.link, i.action) for i in faults.injected] == [("rate_table", "garble")]
    assert stored.status == "failed" and "Aerosmith 1291BR" in stored.reason
    assert stored.unsafe is None  # the STO's bare prompt passes a garbled link
    final = sim_rig.world.table._plan[-1]
    assert (final.rate, final.acceleration) == (0.0, 0.0)
    assert stored.reader.n_samples == stored.outcome.acquisition.samples > 0


def test_a_fault_at_once_and_its_clearing(faults, sim_rig):
    from drivers.interfaces import CommunicationError

    faults.drop("generator")
    with pytest.raises(CommunicationError):
        sim_rig.generator.identify()
    faults.clear("generator")
    assert "DS345" in sim_rig.generator.identify()  # the driver reopened the restored port
    assert [i.action for i in faults.injected] == ["drop", "clear"]


def test_a_fault_on_an_unknown_instrument_fails_in_one_line(pytester):
    pytester.makepyfile(
        """
        def test_unknown(faults):
            faults.drop("shaker")
        """
    )
    recorder = pytester.inline_run()
    (failed,) = [r for r in recorder.getreports("pytest_runtest_logreport") if r.failed]
    assert str(failed.longrepr).strip() == (
        "faults: no served instrument 'shaker'; served: generator, table"
    )


def test_wire_expect_holds_the_ds345_manual_bytes_of_a_sine(wire, sim_rig):
    with wire.expect(
        "generator",
        [
            (b"MENA 0\n", None),
            ACCEPTED,
            (b"FUNC 0\n", None),
            ACCEPTED,
            ("FREQ 10.4\n", None),
            ACCEPTED,
            (b"OFFS 0\n", None),
            ACCEPTED,
            (b"AMPL 1VP\n", b""),
            (b"*ESR?\n", ...),
        ],
    ):
        sim_rig.generator.sine(10.4, 1.0)


def test_wire_expect_names_the_first_exchange_that_differs(wire, sim_rig):
    with (
        pytest.raises(AssertionError, match=r"exchange 4: expected \(b'FREQ 10\.5\\n', b''\), "),
        wire.expect("generator", [(b"MENA 0\n", None), ACCEPTED, (b"FUNC 0\n", None), ACCEPTED,
                                  (b"FREQ 10.5\n", None), ...]),
    ):
        sim_rig.generator.sine(10.4, 1.0)
    with (
        pytest.raises(AssertionError, match=r"1 expected exchange\(s\) never came"),
        wire.expect("generator", [(b"*IDN?\n", ...), (b"*IDN?\n", ...)]),
    ):
        sim_rig.generator.identify()


def test_wire_expect_finds_commands_in_order_within_a_run(run, wire):
    with wire.expect(
        "generator",
        [..., (b"TSRC 0\n", None), ..., (b"*TRG\n", None), ACCEPTED, ..., (b"MENA 0\n", None), ...],
    ):
        run("frequency-sweep", **SWEEP)
    with (
        pytest.raises(AssertionError, match="was not exchanged in order"),
        wire.expect("generator", [..., (b"*TRG\n", None), ..., (b"TSRC 0\n", None), ...]),
    ):
        run("frequency-sweep", **SWEEP)


def test_a_run_files_transcript_replays_as_the_wire_of_the_same_run(run, wire, tmp_path):
    first = run("frequency-sweep", **SWEEP)
    transcript = tmp_path / "sweep.jsonl"
    transcript.write_bytes(b"".join(Event.to_line(e) for e in first.events("SRS DS345")))
    with wire.expect("generator", transcript):
        run("frequency-sweep", **SWEEP)
    assert len(wire.exchanges("generator")) == 2 * len(first.events("SRS DS345"))


def test_the_bytes_each_way_are_those_the_drivers_exchanged(wire, sim_rig):
    table = unwrapped(sim_rig.table)
    before = len(table.transport.transcript)
    sim_rig.table.servo_on()
    sim_rig.table.jog(math.radians(10.0))
    sim_rig.table.status()
    sim_rig.table.stop()
    exchanged = list(table.transport.transcript)[before:]
    assert wire.sent("table") == b"".join(e.sent for e in exchanged)
    assert wire.replied("rate_table") == b"".join(e.received or b"" for e in exchanged)
    assert wire.commands("table")[-1] == b"STO\r"
