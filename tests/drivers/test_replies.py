"""The shared reply readers: any bytes give a value or a ProtocolError, never another exception."""

import math

import pytest
from hypothesis import given
from hypothesis import strategies as st

from drivers.interfaces import ProtocolError
from drivers.replies import parse_float, parse_int, reply_text


def read_float(raw: bytes) -> float:
    return parse_float(reply_text(raw, "instrument", "FREQ?"), raw, "instrument", "FREQ?", "Hz")


def read_int(raw: bytes) -> int:
    text = reply_text(raw, "instrument", "STA")
    return parse_int(text, raw, "instrument", "STA", "a word", -5, 5)


@given(st.binary(max_size=40))
def test_float_replies_give_a_finite_value_or_a_protocol_error(raw):
    try:
        value = read_float(raw)
    except ProtocolError as error:
        assert error.raw == raw
    else:
        assert math.isfinite(value)


@given(st.binary(max_size=40) | st.text(alphabet="0123456789+- ", max_size=30).map(str.encode))
def test_integer_replies_give_a_value_in_range_or_a_protocol_error(raw):
    try:
        value = read_int(raw)
    except ProtocolError as error:
        assert error.raw == raw
    else:
        assert -5 <= value <= 5


@pytest.mark.parametrize(("raw", "value"), [(b" 1.5E+01\r\n", 15.0), (b"-.5", -0.5), (b"+7.", 7.0)])
def test_float_examples(raw, value):
    assert read_float(raw) == value


def test_a_very_long_digit_string_is_a_protocol_error_not_a_value_error():
    with pytest.raises(ProtocolError, match="a word"):
        read_int(b"9" * 5000)


def test_the_echo_is_removed_only_at_the_start():
    assert reply_text(b"\r\nPPO 12\r\n", "i", "PPO", echo="PPO") == "12"
    assert reply_text(b"12 PPO", "i", "PPO", echo="PPO") == "12 PPO"
