"""The subcommands of ``labgyro`` and the helpers they share (argument types, JSON output)."""

import argparse
import json
import math
from collections.abc import Callable
from pathlib import Path
from typing import Any

from labgyro.errors import InputError
from labgyro.units import parse_quantity, parse_quantity_list


def quantity(kind: str) -> Callable[[str], float]:
    """An argparse ``type`` reading one quantity of ``kind`` (see :mod:`labgyro.units`) into SI."""
    return _as_argument_type(lambda text: parse_quantity(text, kind), kind)


def quantity_list(kind: str) -> Callable[[str], list[float]]:
    """An argparse ``type`` reading a comma-separated list of quantities of ``kind`` into SI."""
    return _as_argument_type(lambda text: parse_quantity_list(text, kind), kind)


def add_rig_options(parser: argparse.ArgumentParser) -> argparse._MutuallyExclusiveGroup:
    """``--sim`` or ``--rig CONFIG`` (the simulated rig without either); the group, for more."""
    where = parser.add_mutually_exclusive_group()
    where.add_argument(
        "--sim", action="store_true", help="the simulated rig (the default without --rig)"
    )
    where.add_argument("--rig", type=Path, metavar="CONFIG", help="a rig configuration (TOML)")
    return where


def add_parameter_option(parser: argparse.ArgumentParser, help_text: str) -> None:
    """``--param NAME=VALUE``, repeatable, into ``args.param`` as (name, text) pairs."""
    parser.add_argument(
        "--param",
        action="append",
        default=[],
        metavar="NAME=VALUE",
        type=_name_value,
        help=help_text,
    )


def _name_value(text: str) -> tuple[str, str]:
    name, equals, value = text.partition("=")
    if not (name.strip() and equals):
        raise argparse.ArgumentTypeError(f"parameter {text!r} is not NAME=VALUE")
    return name.strip(), value


def emit_json(document: dict[str, Any]) -> None:
    """Print ``document`` as the one JSON document on stdout (non-finite numbers become null)."""
    print(json.dumps(_finite_or_none(document), indent=2, allow_nan=False))


def json_ready(document: Any) -> Any:
    """``document`` as a reader of :func:`emit_json`'s output gets it back (tuples as lists,
    non-finite numbers as None)."""
    return json.loads(json.dumps(_finite_or_none(document), allow_nan=False))


def _as_argument_type(parse: Callable[[str], Any], kind: str) -> Callable[[str], Any]:
    def convert(text: str) -> Any:
        try:
            return parse(text)
        except InputError as error:
            raise argparse.ArgumentTypeError(str(error)) from None

    convert.__name__ = kind
    return convert


def _finite_or_none(value: Any) -> Any:
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {key: _finite_or_none(item) for key, item in value.items()}
    if isinstance(value, list | tuple):
        return [_finite_or_none(item) for item in value]
    return value
