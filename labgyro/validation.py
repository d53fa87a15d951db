"""Checks of user-supplied numbers that raise an InputError naming the value and the limit."""

import math
import numbers
from enum import Enum
from typing import TypeVar

from labgyro.errors import InputError

E = TypeVar("E", bound=Enum)


def require_finite(label: str, value: float, unit: str = "") -> float:
    """``value`` as a float if it is a finite real number; else InputError naming ``label``."""
    if not (isinstance(value, numbers.Real) and math.isfinite(value)):
        raise InputError(f"{label} {value!r} {unit}".rstrip() + " must be a finite number")
    return float(value)


def require_positive(label: str, value: float, unit: str = "") -> float:
    """``value`` as a float if it is finite and > 0."""
    value = require_finite(label, value, unit)
    if value <= 0.0:
        raise InputError(f"{label} {value!r} {unit}".rstrip() + " must be > 0")
    return value


def require_non_negative(label: str, value: float, unit: str = "") -> float:
    """``value`` as a float if it is finite and >= 0."""
    value = require_finite(label, value, unit)
    if value < 0.0:
        raise InputError(f"{label} {value!r} {unit}".rstrip() + " must be >= 0")
    return value


def require_choice(kind: type[E], value: object, label: str) -> E:
    """``value`` as a member of the enumeration ``kind``; else InputError listing the choices."""
    try:
        return kind(value)
    except ValueError:
        known = ", ".join(str(item.value) for item in kind)
        raise InputError(f"unknown {label} {value!r}; known: {known}") from None
