"""SCPI as IEEE 488.2 and the SCPI 1999 standard parse it, for the byte simulators.

Headers: ``[SOURce[1]:]FREQuency[:CW]`` patterns, short or long form in any case, optional
nodes, numeric suffixes; a program message's commands are separated by ``;`` (outside
quoted strings), a header without a leading colon continuing the previous one's path.
Parameters: numbers with SI prefixes and units (``1 KHZ``, ``200 MV``, ``2 VPP``, ``MHZ``
is mega and ``M`` milli, as IEEE 488.2 has it), ``MINimum``, ``MAXimum``, ``DEFault``,
booleans (``ON``, ``OFF``, 1, 0), character choices (short or long form) and quoted
strings. Every refusal is a :class:`ScpiError` carrying the standard's (code, text).
"""

import math
import re
from collections.abc import Sequence

UNDEFINED_HEADER = (-113, "Undefined header")
HEADER_SUFFIX_OUT_OF_RANGE = (-114, "Header suffix out of range")
SYNTAX_ERROR = (-102, "Syntax error")
DATA_TYPE_ERROR = (-104, "Data type error")
PARAMETER_NOT_ALLOWED = (-108, "Parameter not allowed")
MISSING_PARAMETER = (-109, "Missing parameter")
INVALID_SUFFIX = (-131, "Invalid suffix")
SUFFIX_NOT_ALLOWED = (-138, "Suffix not allowed")
INVALID_STRING_DATA = (-151, "Invalid string data")
TRIGGER_IGNORED = (-211, "Trigger ignored")
SETTINGS_CONFLICT = (-221, "Settings conflict")
DATA_OUT_OF_RANGE = (-222, "Data out of range")
ILLEGAL_PARAMETER = (-224, "Illegal parameter value")
HARDWARE_MISSING = (-241, "Hardware missing")
FILE_NAME_NOT_FOUND = (-256, "File name not found")
QUEUE_OVERFLOW = (-350, "Queue overflow")

#: What SCPI replies for an infinite value.
SCPI_INFINITY = 9.9e37
#: SI prefixes of IEEE 488.2 (7.7.3): ``M`` is milli, ``MA`` mega (but ``MHZ`` and ``MOHM``
#: are mega, below).
PREFIXES = {
    "EX": 1e18, "PE": 1e15, "T": 1e12, "G": 1e9, "MA": 1e6, "K": 1e3,
    "M": 1e-3, "U": 1e-6, "N": 1e-9, "P": 1e-12, "F": 1e-15, "A": 1e-18,
}  # fmt: skip
#: Units whose ``M`` prefix means mega, as IEEE 488.2 makes an exception for them.
MEGA_UNITS = ("HZ", "OHM")
#: A decimal number, then an optional suffix (letters).
_NUMERIC = re.compile(r"([+-]?(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][+-]?\d+)?)\s*([A-Za-z]*)")
#: One header node: letters (and ``*`` for a common command) and an optional suffix.
_NODE = re.compile(r"([*A-Z]+)(\d*)")

Pattern = tuple[tuple[str, str, bool], ...]


class ScpiError(Exception):
    """A command that puts ``(code, text)`` in the error queue and changes nothing."""

    def __init__(self, error: tuple[int, str]) -> None:
        super().__init__(f"{error[0]},{error[1]}")
        self.error = error


def header_pattern(text: str) -> Pattern:
    """``"[SOURce]:FREQuency[:CW]"`` as nodes (short form, long form, optional)."""
    nodes = []
    for part in re.findall(r"\[:?([*A-Za-z]+)\]|:?([*A-Za-z]+)", text):
        name = part[0] or part[1]
        short = "".join(c for c in name if not c.islower())
        nodes.append((short, name.upper(), bool(part[0])))
    return tuple(nodes)


def matches(nodes: Sequence[str], pattern: Pattern) -> bool:
    """Whether the header ``nodes`` (upper case, suffixes removed) spell ``pattern``."""
    if not pattern:
        return not nodes
    (short, long, optional), rest = pattern[0], pattern[1:]
    if nodes and nodes[0] in (short, long) and matches(nodes[1:], rest):
        return True
    return optional and matches(nodes, rest)


def header_nodes(header: str, path: Sequence[str], suffixes: Sequence[str]) -> list[str]:
    """The header's nodes after ``path``, upper case, their numeric suffixes removed.

    A suffix must be one of ``suffixes`` (``""`` and ``"1"`` for one channel): another is
    -114 "Header suffix out of range"; a node that is not letters is -113.
    """
    nodes = list(path)
    for node in header.upper().removeprefix(":").split(":"):
        match = _NODE.fullmatch(node)
        if match is None:
            raise ScpiError(UNDEFINED_HEADER)
        if match.group(2) not in suffixes:
            raise ScpiError(HEADER_SUFFIX_OUT_OF_RANGE)
        nodes.append(match.group(1))
    return nodes


def split_outside_quotes(text: str, separator: str) -> list[str]:
    """``text`` split at ``separator`` where it is not inside a quoted string."""
    parts, current, quote = [], [], ""
    for char in text:
        if quote:
            quote = "" if char == quote else quote
        elif char in "\"'":
            quote = char
        elif char == separator:
            parts.append("".join(current))
            current = []
            continue
        current.append(char)
    parts.append("".join(current))
    return parts


def parameters(argument: str) -> list[str]:
    """The comma-separated parameters of ``argument``, stripped (none for an empty one)."""
    if not argument.strip():
        return []
    return [part.strip() for part in split_outside_quotes(argument, ",")]


def numeric(
    argument: str,
    units: Sequence[str] = (),
    *,
    minimum: float | None = None,
    maximum: float | None = None,
    default: float | None = None,
) -> tuple[float, str]:
    """A numeric parameter as (value in the base unit, the unit written or ``""``).

    ``units``: the units it may carry (``"HZ"``, ``"V"``, ``"VPP"``, ...), each with an SI
    prefix; none: no suffix allowed (-138). MIN, MAX, DEF are ``minimum``, ``maximum`` and
    ``default`` where given (else -224). Not a number: -104; an unknown suffix: -131.
    """
    text = argument.strip()
    if not text:
        raise ScpiError(MISSING_PARAMETER)
    word = text.upper()
    for short, long, value in (
        ("MIN", "MINIMUM", minimum),
        ("MAX", "MAXIMUM", maximum),
        ("DEF", "DEFAULT", default),
    ):
        if word in (short, long):
            if value is None:
                raise ScpiError(ILLEGAL_PARAMETER)
            return value, ""
    match = _NUMERIC.fullmatch(text)
    if match is None:
        raise ScpiError(DATA_TYPE_ERROR)
    number, suffix = float(match.group(1)), match.group(2).upper()
    if not suffix:
        return number, ""
    if not units:
        raise ScpiError(SUFFIX_NOT_ALLOWED)
    for unit in sorted(units, key=len, reverse=True):
        if not suffix.endswith(unit):
            continue
        prefix = suffix.removesuffix(unit)
        if not prefix:
            return number, unit
        if prefix == "M" and unit in MEGA_UNITS:
            return number * 1e6, unit
        if prefix in PREFIXES:
            return number * PREFIXES[prefix], unit
    raise ScpiError(INVALID_SUFFIX)


def integer(argument: str, low: int, high: int) -> int:
    """An integer parameter in ``low`` to ``high`` (a number rounded to it, as SCPI does)."""
    value, _ = numeric(argument, minimum=low, maximum=high)
    value = round(value)
    if not low <= value <= high:
        raise ScpiError(DATA_OUT_OF_RANGE)
    return value


def boolean(argument: str) -> bool:
    """``ON``, ``OFF``, 1 or 0 (any other number: nonzero is on, as SCPI rounds it)."""
    word = argument.strip().upper()
    if not word:
        raise ScpiError(MISSING_PARAMETER)
    if word in ("ON", "OFF"):
        return word == "ON"
    value, _ = numeric(word)
    return round(value) != 0


def choice(argument: str, choices: Sequence[tuple[str, str]]) -> str:
    """A character parameter: one of ``choices`` (short, long) in either form; the short one."""
    word = argument.strip().upper()
    if not word:
        raise ScpiError(MISSING_PARAMETER)
    for short, long in choices:
        if word in (short, long):
            return short
    raise ScpiError(ILLEGAL_PARAMETER)


def string(argument: str) -> str:
    """A quoted string parameter (``"text"`` or ``'text'``, a doubled quote inside is one)."""
    text = argument.strip()
    if not text:
        raise ScpiError(MISSING_PARAMETER)
    if len(text) < 2 or text[0] not in "\"'" or text[-1] != text[0]:
        raise ScpiError(INVALID_STRING_DATA)
    quote = text[0]
    return text[1:-1].replace(quote * 2, quote)


def quoted(text: str) -> str:
    """``text`` as a SCPI string reply: in double quotes, a quote inside doubled."""
    return '"' + text.replace('"', '""') + '"'


def number_reply(value: float) -> str:
    """A number as the 33500 replies it (``+1.00000000000000E+03``; infinity 9.9E37)."""
    if value == math.inf:
        value = SCPI_INFINITY
    return f"{value + 0.0:+.14E}"


def event_bit(code: int) -> int:
    """The standard event register bit (IEEE 488.2) an error of ``code`` sets."""
    if -199 <= code <= -100:
        return 1 << 5  # command error
    if -299 <= code <= -200:
        return 1 << 4  # execution error
    if -499 <= code <= -400:
        return 1 << 2  # query error
    return 1 << 3  # device-dependent error (-300s and the instrument's own codes)
