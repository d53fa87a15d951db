"""The DS345 simulator's framing, its modulation settings and status enables, bytes by hand.

The truth is INSTRUMENTS.md (the DS360's manual, which shares the syntax): a command ends
with LF or CR on RS-232, each query of a ``;``-separated line gets its own reply ending with
CR; the status byte's bit 5 summarises the events ``*ESE`` enables and bit 6 the bits
``*SRE`` enables (IEEE 488.2).
"""

import pytest

from sim_backends.config import DS345Wire
from sim_backends.ds345_sim import DS345Simulator


@pytest.mark.parametrize("end", [b"\n", b"\r", b"\r\n"], ids=["LF", "CR", "CR LF"])
def test_a_command_ends_at_lf_or_cr_and_nothing_runs_before(world, end):
    simulator = DS345Simulator(world)
    assert simulator.feed(b"FREQ 12.5") == b""
    assert world.generator.frequency == 1000.0  # no terminator yet: not run
    assert simulator.feed(end) == b""
    assert world.generator.frequency == 12.5
    assert simulator.feed(b"FREQ?" + end) == b"12.500000\r"
    assert simulator.feed(b"*ESR?" + end) == b"0\r"  # CR LF's LF ended an empty command


def test_each_query_of_a_line_gets_its_own_reply_with_its_terminator(world):
    simulator = DS345Simulator(world)
    replies = simulator.feed(b"FREQ 20;AMPL 1VP;FREQ?;AMPL?;OFFS?\r")
    assert replies == b"20.000000\r1.000000VP\r0.000000\r"


def test_a_gpib_style_simulator_replies_with_lf_and_one_that_takes_only_cr_ignores_lf(world):
    gpib = DS345Simulator(world, DS345Wire(terminators=(b"\n",), reply_terminator=b"\n"))
    assert gpib.feed(b"FREQ?\r") == b""  # a CR does not end a command here
    assert gpib.feed(b"\n") == b"1000.000000\n"
    cr_only = DS345Simulator(world, DS345Wire(terminators=(b"\r",)))
    assert cr_only.feed(b"FREQ?\n") == b""
    assert cr_only.feed(b"\r") == b"1000.000000\r"


@pytest.mark.parametrize(
    ("setting", "query", "reply"),
    [
        (b"DPTH 50", b"DPTH?", b"50.000000"),
        (b"DPTH -100", b"DPTH?", b"-100.000000"),  # double sideband suppressed carrier
        (b"FDEV 2.5", b"FDEV?", b"2.500000"),
        (b"PDEV 180", b"PDEV?", b"180.000000"),
        (b"BCNT 30000", b"BCNT?", b"30000"),
        (b"*ESE 36", b"*ESE?", b"36"),
        (b"*SRE 32", b"*SRE?", b"32"),
        (b"*PSC 0", b"*PSC?", b"0"),
        (b"DENA 8", b"DENA?", b"8"),
        (b"ATTL 1", b"ATTL?", b"1"),
        (b"AECL 1", b"AECL?", b"1"),
    ],
)
def test_the_modulation_settings_and_the_status_enables_read_back(world, setting, query, reply):
    simulator = DS345Simulator(world)
    assert simulator.feed(setting + b"\n" + query + b"\n*ESR?\n") == reply + b"\r0\r"


@pytest.mark.parametrize(
    "setting",
    [
        b"DPTH 101",
        b"DPTH -101",
        b"FDEV -1",
        b"FDEV 31e6",
        b"PDEV 7200",
        b"BCNT 0",
        b"BCNT 30001",
        b"*ESE 256",
        b"*PSC 2",
        b"DENA -1",
    ],
)
def test_a_value_outside_its_range_is_an_execution_error_and_changes_nothing(world, setting):
    simulator = DS345Simulator(world)
    mnemonic = setting.split()[0]
    before = simulator.feed(mnemonic + b"?\n")
    assert simulator.feed(setting + b"\n*ESR?\n") == b"16\r"
    assert simulator.feed(mnemonic + b"?\n") == before


def test_the_ranges_are_wire_settings(world):
    wire = DS345Wire(min_am_depth=0.0, max_fm_span=1e3, max_pm_span=360.0, max_burst_count=10)
    simulator = DS345Simulator(world, wire)
    for setting in (b"DPTH -1", b"FDEV 1001", b"PDEV 361", b"BCNT 11"):
        assert simulator.feed(setting + b"\n*ESR?\n") == b"16\r", setting
    for setting in (b"DPTH 0", b"FDEV 1000", b"PDEV 360", b"BCNT 10"):
        assert simulator.feed(setting + b"\n*ESR?\n") == b"0\r", setting


def test_ese_decides_what_sets_the_event_summary_bit_and_sre_the_request_bit(world):
    simulator = DS345Simulator(world)
    simulator.feed(b"*ESE 16\nBOGUS\n")  # a command error (bit 5), not enabled
    assert simulator.feed(b"*STB? 5\n") == b"0\r"
    simulator.feed(b"FREQ 1e9\n")  # an execution error (bit 4), enabled
    assert simulator.feed(b"*STB? 5;*STB? 6\n") == b"1\r0\r"
    simulator.feed(b"*SRE 32\n")
    assert simulator.feed(b"*STB? 6\n") == b"1\r"
    assert simulator.feed(b"*ESR?\n") == b"48\r"
    assert simulator.feed(b"*STB? 5;*STB? 6\n") == b"0\r0\r"


def test_the_modulation_settings_are_saved_and_recalled(world):
    simulator = DS345Simulator(world)
    simulator.feed(b"DPTH 30\nBCNT 7\n*SAV 2\nDPTH 90\nBCNT 1\n*RCL 2\n")
    assert simulator.feed(b"DPTH?;BCNT?\n") == b"30.000000\r7\r"
    simulator.feed(b"*RST\n")
    assert simulator.feed(b"DPTH?;BCNT?\n") == b"100.000000\r1\r"
