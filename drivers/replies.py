"""Reading instrument replies: bytes to text to numbers, or a ProtocolError with the bytes.

Every function here either returns a value or raises :class:`ProtocolError`; no other
exception escapes, whatever the bytes.
"""

import math
import re

from drivers.interfaces import ProtocolError

#: A decimal number with optional sign, fraction and exponent; no inf, no nan.
_NUMBER = re.compile(r"[+-]?(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][+-]?\d+)?")
_INTEGER = re.compile(r"[+-]?\d{1,18}")  # int() refuses very long digit strings

_REMEDY = (
    "check that the instrument on the port is the one configured and that its settings "
    "(terminators, echo, error markers) match it; the transcript holds the exchange"
)


def malformed(instrument: str, command: str, raw: bytes, expected: str) -> ProtocolError:
    """The ProtocolError for a reply that is not ``expected`` (e.g. ``"a number in deg"``)."""
    return ProtocolError(instrument, command, f"the reply is not {expected}", _REMEDY, raw)


def reply_text(raw: bytes, instrument: str, command: str, *, echo: str = "") -> str:
    """``raw`` as ASCII text without surrounding whitespace and without a leading ``echo``."""
    try:
        text = raw.decode("ascii").strip()
    except UnicodeDecodeError:
        raise malformed(instrument, command, raw, "ASCII text") from None
    if echo and text.startswith(echo):
        text = text[len(echo) :].strip()
    return text


def parse_float(text: str, raw: bytes, instrument: str, command: str, expected: str) -> float:
    """``text`` (from ``raw``) read as one finite decimal number."""
    if _NUMBER.fullmatch(text) is None:
        raise malformed(instrument, command, raw, expected)
    value = float(text)
    if not math.isfinite(value):
        raise malformed(instrument, command, raw, f"{expected} within the range of a float")
    return value


def parse_int(
    text: str, raw: bytes, instrument: str, command: str, expected: str, low: int, high: int
) -> int:
    """``text`` (from ``raw``) read as one integer in [low, high]."""
    if _INTEGER.fullmatch(text) is None:
        raise malformed(instrument, command, raw, expected)
    value = int(text)
    if not low <= value <= high:
        raise malformed(instrument, command, raw, f"{expected} in [{low}, {high}]")
    return value
