"""The configuration of a test's rig: a rig file, then the test's markers.

:func:`simulated_config` applies overrides written as in a rig file's ``[simulation]``
table to a configuration: the world's keys (``damping_ratio = 0.01``,
``operator_response_time = "75 s"``) and, under a section's name, the simulated
instrument's quirks (``generator = {min_amplitude = "0 V"}`` for
``[simulation.generator]``). They are read by the rig file's own parser, so an unknown
key or a wrong unit is the same one-line error a rig file gets, naming the known keys.
"""

import copy
import dataclasses
from pathlib import Path
from typing import Any

from labgyro.rig_config import DEFAULT_RIG, RigConfig, config_from_document, load_rig_config


def base_config(hardware_file: str | None) -> RigConfig:
    """labgyro's simulated rig file, or ``hardware_file`` (the real rig of a hardware test)."""
    return load_rig_config(hardware_file if hardware_file is not None else DEFAULT_RIG)


def as_config(given: Any) -> RigConfig:
    """``given`` (a RigConfig, or a rig file's path) as a RigConfig."""
    if isinstance(given, RigConfig):
        return given
    if isinstance(given, str | Path):
        return load_rig_config(given)
    raise TypeError(
        f"sim_rig_config gave {type(given).__name__}; give a RigConfig or a rig file's path"
    )


def simulated_config(base: RigConfig | None = None, **overrides: Any) -> RigConfig:
    """``base`` (default: labgyro's simulated rig) with ``[simulation]`` ``overrides``.

    Values are written as in the rig file (text with units, numbers, tables as dicts).
    Only the overridden keys change: everything else is ``base``'s, however it was made.
    InputError names an unknown key and the known ones, or a value that is refused.
    """
    base = base if base is not None else load_rig_config(DEFAULT_RIG)
    if not overrides:
        return base
    document = copy.deepcopy(base.document)
    simulation = document.setdefault("simulation", {})
    if not isinstance(simulation, dict):
        simulation = document["simulation"] = {}
    for key, value in overrides.items():
        if isinstance(value, dict) and isinstance(simulation.get(key), dict):
            simulation[key] = {**simulation[key], **value}
        else:
            simulation[key] = value
    read = config_from_document(document, source=f"{Path(base.source).name} with overrides")
    changed = {key: getattr(read.simulation, key) for key in overrides}
    return dataclasses.replace(
        base,
        simulation=dataclasses.replace(base.simulation, **changed),
        document=document,
    )


def realtime_config(config: RigConfig) -> RigConfig:
    """``config`` at speed 1 with the DAQmx buffer its rig file gives (the card's by default)."""
    written = config.document.get("daq", {}) if isinstance(config.document, dict) else {}
    buffer = written.get("buffer_samples") if isinstance(written, dict) else None
    default = type(config.daq)().buffer_samples
    daq = dataclasses.replace(config.daq, buffer_samples=buffer or default)
    return simulated_config(dataclasses.replace(config, daq=daq), speed=1)


def marker_overrides(node: Any) -> dict[str, Any]:
    """The ``sim_rig`` markers' keyword overrides, the closest marker winning.

    TypeError for positional arguments (the marker takes keys only).
    """
    overrides: dict[str, Any] = {}
    for marker in reversed(list(node.iter_markers("sim_rig"))):
        if marker.args:
            raise TypeError(
                f"the sim_rig marker takes [simulation] keys by name, not {marker.args!r}"
            )
        overrides.update(marker.kwargs)
    return overrides
