"""Each role's commanded state, folded from the commands that passed through the rig, and in words.

The ledger (:mod:`labgyro.ledger`) enters every command; a role's *fold* turns the
sequence into a state: the table's servo, motion and limits, the generator's output and
modulation, the shaker's mode. The fold knows the interface's methods and the drivers'
common extras (``set_frequency``, ``output_off``); any other command is kept as
``other``, the call as it was given. A role's *describe* says the state in words, with
the live readings, for the GUI's banner and instruments table.

Rates are rad/s, frequencies Hz, amplitudes V peak-to-peak, as the interfaces take them.
"""

import math
from collections.abc import Callable, Mapping
from typing import Any

from labgyro.ledger import Command, InstrumentView

#: |rate| below which a table counts as at rest, rad/s (0.1 deg/s).
REST_RATE = math.radians(0.1)

Describe = Callable[[InstrumentView], str]


def _common(state: dict[str, Any], command: Command) -> dict[str, Any]:
    state["by"], state["since"] = command.by, command.at
    if command.outcome.startswith("failed"):
        state["failed"] = f"{command.text} {command.outcome}"
    else:
        state.pop("failed", None)
    return state


# -- the rate table --------------------------------------------------------------------------

_TABLE_STOPS = ("stop", "safe_state", "close", "servo_off", "restore_safety")
#: The table's settings: method -> (state key, the parameter that carries it).
_TABLE_SETTINGS = {
    "set_max_rate": ("max_rate", "rate"),
    "set_acceleration": ("acceleration", "acceleration"),
    "set_profile_velocity": ("profile_velocity", "rate"),
}


def fold_table(state: dict[str, Any], command: Command) -> dict[str, Any]:
    """The table's commanded state: ``servo``, ``motion``, ``max_rate``, ``acceleration``."""
    method, arguments = command.method, command.arguments
    if method == "servo_on":
        state["servo"] = "on"
    elif method == "jog":
        state["motion"] = {"kind": "jog", "rate": arguments["rate"], "at": command.at}
    elif method in ("move_relative", "move_absolute"):
        kind = "move by" if method == "move_relative" else "move to"
        state["motion"] = {"kind": kind, "angle": arguments["angle"], "at": command.at}
    elif method == "home":
        state["motion"] = {"kind": "home", "at": command.at}
    elif method in _TABLE_STOPS:
        previous = state.get("motion") or {}
        if previous.get("kind") != "stop":
            state["motion"] = {"kind": "stop", "from": previous, "at": command.at}
        if method == "servo_off":
            state["servo"] = "off"
    elif method in _TABLE_SETTINGS:
        key, parameter = _TABLE_SETTINGS[method]
        state[key] = arguments[parameter]
    else:
        state["other"] = command.text
    return _common(state, command)


def table_rate(view: InstrumentView) -> float | None:
    """The table's newest rate reading, rad/s (from ``rate()`` or ``status()``), or None."""
    readings = [view.readings.get("rate"), view.readings.get("status")]
    newest = max((r for r in readings if r is not None), key=lambda r: r.at, default=None)
    if newest is None:
        return None
    value = newest.value
    return float(getattr(value, "rate", value))


def table_at_rest(view: InstrumentView) -> bool:
    """Whether the table was told to stop and a reading taken since reports it at rest."""
    motion = view.commanded.get("motion") or {}
    if motion.get("kind") != "stop":
        return False
    readings = [view.readings.get(name) for name in ("rate", "status")]
    since = [r for r in readings if r is not None and r.at >= motion["at"]]
    if not since:
        return False
    newest = max(since, key=lambda r: r.at)
    return abs(float(getattr(newest.value, "rate", newest.value))) < REST_RATE


def describe_table(view: InstrumentView) -> str:
    """``servo on; jog +180 deg/s; reads +179.98 deg/s`` and the like."""
    state = view.commanded
    parts = [f"servo {state['servo']}"] if "servo" in state else []
    motion = state.get("motion") or {}
    kind = motion.get("kind")
    rate = table_rate(view)
    if kind == "jog":
        parts.append(f"jog {math.degrees(motion['rate']):+.3f} deg/s")
    elif kind in ("move by", "move to"):
        parts.append(f"{kind} {math.degrees(motion['angle']):.3f} deg")
    elif kind == "home":
        parts.append("home")
    elif kind == "stop":
        if table_at_rest(view):
            parts.append("stopped, at rest")
        else:
            before = motion.get("from") or {}
            from_rate = rate if rate is not None else before.get("rate")
            origin = f" from {math.degrees(from_rate):+.1f} deg/s" if from_rate else ""
            parts.append(f"STO sent; decelerating{origin}")
    if rate is not None:
        parts.append(f"reads {math.degrees(rate):+.3f} deg/s")
    if "other" in state:
        parts.append(f"last: {state['other']}")
    if "failed" in state:
        parts.append(f"FAILED: {state['failed']}")
    return "; ".join(parts) or "nothing commanded yet"


# -- the generator ---------------------------------------------------------------------------

_GENERATOR_SAFE = ("safe_state", "close", "restore_safety")
#: The output's settings: method -> the parameter (and the output's key) it sets.
_GENERATOR_SETTINGS = {
    "set_frequency": "frequency",
    "set_amplitude": "amplitude_vpp",
    "set_offset": "offset",
}


def fold_generator(state: dict[str, Any], command: Command) -> dict[str, Any]:
    """The generator's commanded state: ``output`` (waveform, frequency, amplitude, offset),
    ``modulation`` (a sweep, or None) and ``relay`` where the kind has one."""
    method, arguments = command.method, command.arguments
    output = dict(state.get("output") or {})
    if method == "sine":
        output = {
            "waveform": "sine",
            "frequency": arguments["frequency"],
            "amplitude_vpp": arguments["amplitude_vpp"],
            "offset": arguments.get("offset", 0.0),
        }
        state["modulation"] = None
    elif method == "retune":
        output["frequency"] = arguments["frequency"]
        output["amplitude_vpp"] = arguments["amplitude_vpp"]
    elif method in _GENERATOR_SETTINGS:
        parameter = _GENERATOR_SETTINGS[method]
        output[parameter] = arguments[parameter]
    elif method == "set_off_amplitude":
        output["amplitude_vpp"] = "minimum"
    elif method in ("linear_sweep", "log_sweep"):
        state["modulation"] = {
            "kind": "linear sweep" if method == "linear_sweep" else "log sweep",
            "start": arguments["start"],
            "stop": arguments["stop"],
            "rate": arguments["rate"],
            "continuous": arguments.get("continuous", False),
            "triggered": None,
        }
    elif method == "trigger" and state.get("modulation"):
        state["modulation"] = {**state["modulation"], "triggered": command.at}
    elif method == "modulation_off":
        state["modulation"] = None
    elif method in _GENERATOR_SAFE:
        output = {**output, "amplitude_vpp": "minimum", "offset": 0.0}
        state["modulation"] = None
        state["safe"] = command.at
    elif method in ("output_on", "output_off"):
        state["relay"] = "closed" if method == "output_on" else "open"
    else:
        state["other"] = command.text
    if method not in _GENERATOR_SAFE:
        state.pop("safe", None)
    state["output"] = output
    return _common(state, command)


def describe_generator(view: InstrumentView) -> str:
    """``linear sweep 5-15 Hz at 0.01 Hz, 1 Vpp (triggered)``, ``sine 10.4 Hz, 1 Vpp`` ..."""
    state = view.commanded
    output = state.get("output") or {}
    amplitude = output.get("amplitude_vpp")
    level = (
        "minimum amplitude"
        if amplitude == "minimum"
        else f"{amplitude:g} Vpp"
        if isinstance(amplitude, float | int)
        else ""
    )
    sweep = state.get("modulation")
    parts = []
    if sweep:
        spread = f"{sweep['kind']} {sweep['start']:g}-{sweep['stop']:g} Hz at {sweep['rate']:g} Hz"
        started = " (triggered)" if sweep["triggered"] is not None else " (armed)"
        parts.append(spread + (", " + level if level else "") + started)
    elif output:
        frequency = output.get("frequency")
        head = output.get("waveform", "output")
        if frequency is not None:
            head += f" {frequency:g} Hz"
        if "safe" in state:
            head = "safe state: " + head
        parts.append(head + (", " + level if level else ""))
    if "relay" in state:
        parts.append(f"output relay {state['relay']}")
    if "other" in state:
        parts.append(f"last: {state['other']}")
    if "failed" in state:
        parts.append(f"FAILED: {state['failed']}")
    return "; ".join(parts) or "nothing commanded yet"


# -- the shaker ------------------------------------------------------------------------------


def fold_shaker(state: dict[str, Any], command: Command) -> dict[str, Any]:
    """The shaker's commanded ``mode``: off, white noise at a level, or a sine."""
    method, arguments = command.method, command.arguments
    if method in ("off", "safe_state", "close"):
        state["mode"] = {"kind": "off"}
    elif method == "white_noise":
        state["mode"] = {"kind": "white noise", "level": arguments["level"]}
    elif method == "sine":
        state["mode"] = {
            "kind": "sine",
            "frequency": arguments["frequency"],
            "level": arguments["level"],
        }
    else:
        state["other"] = command.text
    return _common(state, command)


def describe_shaker(view: InstrumentView) -> str:
    """``white noise 0.5 V RMS``, ``sine 2 Hz, 0.3 V``, ``off``."""
    mode = view.commanded.get("mode") or {}
    kind = mode.get("kind")
    if kind == "white noise":
        text = f"white noise {mode['level']:g} V RMS"
    elif kind == "sine":
        text = f"sine {mode['frequency']:g} Hz, {mode['level']:g} V"
    else:
        text = kind or "nothing commanded yet"
    return text + (f"; last: {view.commanded['other']}" if "other" in view.commanded else "")


# -- any other instrument --------------------------------------------------------------------


def fold_any(state: dict[str, Any], command: Command) -> dict[str, Any]:
    """A role without rules of its own: the last command, as given."""
    state["last"] = command.text
    return _common(state, command)


def describe_any(view: InstrumentView) -> str:
    """The last command, or what it last read."""
    if "last" in view.commanded:
        return f"last: {view.commanded['last']}"
    return _readings(view.readings) or "nothing commanded yet"


def _readings(readings: Mapping[str, Any]) -> str:
    return ", ".join(f"{name} {reading.value!r}" for name, reading in readings.items())
