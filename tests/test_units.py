"""Quantities on the command line: units converted to SI, bad text refused with a clear message."""

import math

import pytest

from labgyro.errors import InputError
from labgyro.units import UNITS, parse_quantity, parse_quantity_list, si_unit


@pytest.mark.parametrize(
    "text, kind, expected",
    [
        ("360deg/s", "angular_rate", 2 * math.pi),
        ("6.2832rad/s", "angular_rate", 6.2832),
        ("6.2832", "angular_rate", 6.2832),
        ("60 rpm", "angular_rate", 2 * math.pi),
        ("-1rev/s", "angular_rate", -2 * math.pi),
        ("2pi", "angular_rate", 2 * math.pi),
        ("pi", "angle", math.pi),
        ("0.5 pi rad", "angle", math.pi / 2),
        ("45deg", "angle", math.pi / 4),
        ("10.4Hz", "frequency", 10.4),
        ("1.5kHz", "frequency", 1500.0),
        ("2.5%", "dimensionless", 0.025),
        ("1e-4", "dimensionless", 1e-4),
        ("9ms", "time", 9e-3),
        ("12.5um", "length", 12.5e-6),
        ("250mV", "voltage", 0.25),
    ],
)
def test_quantities_are_read_into_si(text, kind, expected):
    assert parse_quantity(text, kind) == pytest.approx(expected, rel=1e-15)


def test_a_bare_number_is_si_for_every_kind():
    for kind in UNITS:
        assert parse_quantity("3.5", kind) == 3.5
        assert UNITS[kind][si_unit(kind)] == 1.0


def test_unknown_unit_names_the_text_and_the_accepted_units():
    with pytest.raises(InputError) as raised:
        parse_quantity("3furlong/s", "angular_rate", name="--rate")
    message = str(raised.value)
    assert message.startswith("--rate: unknown unit 'furlong/s' in '3furlong/s'")
    assert "rad/s, deg/s, rpm, rev/s" in message


def test_unit_of_another_kind_is_refused():
    with pytest.raises(InputError, match="unknown unit 'Hz'"):
        parse_quantity("10Hz", "angular_rate")


@pytest.mark.parametrize("text", ["", "abc", "1.2.3", "--5", "1e999"])
def test_text_that_is_no_number_is_refused(text):
    with pytest.raises(InputError, match=repr(text).replace("(", r"\(").replace("+", r"\+")):
        parse_quantity(text, "frequency")


def test_lists_are_read_item_by_item():
    assert parse_quantity_list("0,2pi, 360deg/s", "angular_rate") == pytest.approx(
        [0.0, 2 * math.pi, 2 * math.pi]
    )
    with pytest.raises(InputError, match="comma-separated"):
        parse_quantity_list("1,,2", "angular_rate")
