"""The seam's data types and error hierarchy."""

import numpy as np
import pytest

from drivers.interfaces import (
    Block,
    CommandRejected,
    CommunicationError,
    DataLossError,
    InstrumentError,
    InstrumentTimeout,
    InterlockError,
    LimitError,
    ProtocolError,
    SafeStateError,
)


def test_every_error_message_names_instrument_command_problem_and_remedy():
    error = LimitError("Aerosmith 1291BR (COM3)", "JOG600", "rate too high", "lower it")
    assert str(error) == (
        "Aerosmith 1291BR (COM3), command 'JOG600': rate too high. Remedy: lower it"
    )
    assert (error.instrument, error.command, error.problem, error.remedy) == (
        "Aerosmith 1291BR (COM3)",
        "JOG600",
        "rate too high",
        "lower it",
    )


def test_protocol_errors_carry_the_raw_bytes():
    error = CommandRejected("DS345", "FREQ 1", "rejected", "check it", b"16")
    assert error.raw == b"16" and "b'16'" in str(error)


@pytest.mark.parametrize(
    ("kind", "parent"),
    [
        (CommunicationError, InstrumentError),
        (InstrumentTimeout, CommunicationError),
        (ProtocolError, InstrumentError),
        (CommandRejected, ProtocolError),
        (LimitError, InstrumentError),
        (InterlockError, InstrumentError),
        (DataLossError, InstrumentError),
        (SafeStateError, InstrumentError),
    ],
)
def test_the_hierarchy_has_one_root(kind, parent):
    assert issubclass(kind, parent)
    assert not issubclass(InstrumentTimeout, TimeoutError)  # no confusion with the builtin


def test_a_block_knows_its_time_and_successor():
    block = Block(200, 1000.0, ("a", "b"), ("m", "V"), np.zeros((50, 2)))
    assert (block.t0, block.n_samples, block.next_index) == (0.2, 50, 250)


@pytest.mark.parametrize(
    ("units", "data", "rate", "match"),
    [
        (("m", "V"), np.zeros((5, 3)), 1.0, "one column for each"),
        (("m", "V"), np.zeros(5), 1.0, "one column for each"),
        (("m",), np.zeros((5, 2)), 1.0, "1 units given for 2 channels"),
        (("m", "V"), np.zeros((5, 2)), 0.0, "sample rate 0.0 Hz"),
    ],
)
def test_a_malformed_block_is_refused(units, data, rate, match):
    with pytest.raises(ValueError, match=match):
        Block(0, rate, ("a", "b"), units, data)
