"""The rig configuration file (TOML): which instrument fills each role, its backend and
port, the channel map, probe calibrations, the amplifier and the rig's safety limits.

Read with :func:`load_rig_config` (or :func:`parse_rig_config` from text) into a
:class:`RigConfig`, SI inside. Each instrument's section (``[table]``, ``[generator]``,
``[shaker]``, ``[daq]``, and a plug-in role's) names its ``model``, the default being
the thesis's instrument; that model's kind (:mod:`labgyro.instruments`) says which keys
the section and its ``[simulation.<section>]`` take and checks them. Quantities are
written with units (``"500 deg/s"``, ``"10 V/mm"``, ``"1 kHz"``); a bare number is SI.
Every error is an :class:`~labgyro.errors.InputError` naming the file, the key, the
value and the limit: an unknown key, a wrong unit, a limit beyond the instrument's
rating. The parser is the standard library's ``tomllib``: data only, nothing is executed.

The complete, commented examples are ``protocols/rigs/simulated.toml`` (the default when
no configuration is given), ``protocols/rigs/thesis-hardware.toml`` and
``protocols/rigs/keysight-33500.toml``.
"""

import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from labgyro.errors import InputError
from labgyro.instruments import ROLES, InstrumentKind
from labgyro.instruments import kind as instrument_kind
from labgyro.instruments import roles as instrument_roles
from labgyro.instruments.aerosmith_1291br import SimulatedTableConfig, TableConfig
from labgyro.instruments.base import SerialPortConfig
from labgyro.instruments.ds345 import GeneratorConfig, SimulatedGeneratorConfig
from labgyro.instruments.kcf_shaker import ShakerConfig
from labgyro.instruments.ni_daq import DaqConfig, SimulatedDaqConfig
from labgyro.units import parse_quantity

#: Where the example configurations live.
RIG_FOLDER = Path(__file__).resolve().parent.parent / "protocols" / "rigs"
DEFAULT_RIG = RIG_FOLDER / "simulated.toml"

#: Ratings of the instruments, SI: a configured limit beyond one is refused.
#: The 1291BR's true maximum rate is unknown; the thesis runs it to MXV500 (500 deg/s).
RATINGS = {
    "max_rate": (math.radians(500.0), "rad/s", "the 1291BR's rate as the thesis runs it"),
    "max_acceleration": (math.radians(500.0), "rad/s^2", "the 1291BR's acceleration limit"),
    "max_excitation_vpp": (10.0, "Vpp", "the DS345's largest amplitude"),
    "max_excitation_frequency": (30.2e6, "Hz", "the DS345's largest sine frequency"),
    "max_shaker_level": (10.0, "V", "the PA5100's input rating"),
}

LINKS = ("pty", "tcp")


@dataclass(frozen=True)
class Limits:
    """The rig's safety limits, SI; every protocol step is checked against them.

    Attributes:
        max_rate: largest |table rate|, rad/s.
        max_acceleration: table acceleration, rad/s^2 (also what ACL is set to).
        max_excitation_vpp: largest generator amplitude, V peak-to-peak.
        max_excitation_frequency: largest generator frequency, Hz.
        max_shaker_level: largest shaker drive level (RMS for noise, peak for sine), V.
        max_run_time: longest protocol run the dry run accepts, s (nobody may leave the
            rig unattended while it runs, so a plan of days is a mistake).
    """

    max_rate: float = math.radians(500.0)
    max_acceleration: float = math.radians(360.0)
    max_excitation_vpp: float = 5.0
    max_excitation_frequency: float = 100.0
    max_shaker_level: float = 2.0
    max_run_time: float = 8 * 3600.0


@dataclass(frozen=True)
class SimulationConfig:
    """The simulated rig's world: ring, noise, seed, pace and how drivers reach it.

    Attributes:
        speed: 0 for as fast as possible (virtual time), else real time times ``speed``.
        link: ``pty`` (pseudo-terminals, POSIX) or ``tcp`` (127.0.0.1).
        ring_frequency: stationary natural frequency the ring is calibrated to, Hz.
        damping_ratio: zeta.
        probe_noise: RMS voltage noise of each probe, V.
        point_mass_fraction, point_mass_angle: a mass anomaly (fraction, rad).
        point_mass_share: the share of the ring's mass in the n = 2 mode, (0, 1]; a point
            mass weighs fraction / share of it (manuals/theory.md section 3).
        probe_gains: (channel, gain) pairs: that probe's true sensitivity is its
            channel's calibration times gain (a probe that reads other than its sheet
            says); ``{ node = 1.1 }`` in the file.
        seed: seed of every random stream of the world.
        operator_response_time: rig time the simulated operator takes at each prompt
            before answering and acting, s (0: at once).
        table, generator, daq: the simulated instruments' own quirks
            (``[simulation.table]``, ``[simulation.generator]``, ``[simulation.daq]``),
            as their instrument kinds read them (:mod:`labgyro.instruments`).
    """

    speed: float = 0.0
    link: str = "pty"
    ring_frequency: float = 10.4
    damping_ratio: float = 0.005
    probe_noise: float = 1e-3
    point_mass_fraction: float = 0.0
    point_mass_angle: float = 0.0
    point_mass_share: float = 1.0
    probe_gains: tuple[tuple[str, float], ...] = ()
    shaker_coupling: float = 0.05
    seed: int = 0
    operator_response_time: float = 0.0
    table: Any = field(default_factory=SimulatedTableConfig)
    generator: Any = field(default_factory=SimulatedGeneratorConfig)
    daq: Any = field(default_factory=SimulatedDaqConfig)


@dataclass(frozen=True)
class RigConfig:
    """Everything :func:`labgyro.rig.build_rig` needs, SI; ``source`` names the file.

    ``table``, ``generator``, ``shaker``, ``daq``: each role's section as its kind read it
    (``generator`` is a DS345's or a 33500's); ``others``: plug-in roles' sections.
    """

    name: str = "rig"
    source: str = "<defaults>"
    data_directory: Path = Path("runs")
    limits: Limits = field(default_factory=Limits)
    table: TableConfig = field(default_factory=TableConfig)
    generator: SerialPortConfig = field(default_factory=GeneratorConfig)
    shaker: ShakerConfig = field(default_factory=ShakerConfig)
    daq: DaqConfig = field(default_factory=DaqConfig)
    amplifier_gain: float = 10.0
    simulation: SimulationConfig = field(default_factory=SimulationConfig)
    document: dict[str, Any] = field(default_factory=dict)
    others: dict[str, Any] = field(default_factory=dict)

    @property
    def instruments(self) -> dict[str, Any]:
        """Each instrument's section (its configuration) by section, in the safe state's order.

        The rig's four roles, then the sections of plug-in roles the file names
        (:attr:`others`).
        """
        sections = {"table": self.table, "generator": self.generator, "shaker": self.shaker}
        sections = {**sections, "daq": self.daq, **self.others}
        return dict(sorted(sections.items(), key=lambda item: self.kind(item[0]).safe_order))

    def kind(self, section: str) -> InstrumentKind:
        """The instrument kind configured in ``section`` (its ``model``)."""
        config = self.others.get(section) or getattr(self, section)
        return instrument_kind(section, config.model)

    @property
    def simulated(self) -> bool:
        """Whether any instrument is simulated (the rig then has a world)."""
        return any(
            getattr(config, "backend", "") == "simulated" for config in self.instruments.values()
        )

    @property
    def backend(self) -> str:
        """The run's backend as recorded: replay, simulated or hardware, in that precedence."""
        if self.daq.backend == "replay":
            return "replay"
        return "simulated" if self.simulated else "hardware"


# -- parsing -------------------------------------------------------------------------------

#: For each section, each key and how to read it: a units kind, or a kind of
#: :meth:`_Reader.value` (str, int, float, bool, bytes, byte-strings, strings, fault-bits);
#: ``table`` keys are read as their own sections, ``list`` keys are passed on as written.
#: The instruments' sections are their kinds' (:mod:`labgyro.instruments`).
_SCHEMA: dict[str, dict[str, str]] = {
    "": {"name": "str", "data_directory": "str"},
    "limits": {
        "max_rate": "angular_rate",
        "max_acceleration": "angular_acceleration",
        "max_excitation_vpp": "voltage",
        "max_excitation_frequency": "frequency",
        "max_shaker_level": "voltage",
        "max_run_time": "time",
    },
    "amplifier": {"gain": "float"},
    "simulation": {
        "speed": "float",
        "link": "str",
        "ring_frequency": "frequency",
        "damping_ratio": "float",
        "probe_noise": "voltage",
        "point_mass_fraction": "dimensionless",
        "point_mass_angle": "angle",
        "point_mass_share": "dimensionless",
        "probe_gains": "gains",
        "shaker_coupling": "float",
        "seed": "int",
        "operator_response_time": "time",
    },
}


def load_rig_config(path: Path | str | None = None) -> RigConfig:
    """The configuration in ``path`` (default: the simulated rig's example)."""
    path = Path(path) if path is not None else DEFAULT_RIG
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as error:
        raise InputError(f"rig configuration {str(path)!r} cannot be read ({error})") from None
    except UnicodeDecodeError as error:
        raise InputError(f"rig configuration {str(path)!r} is not UTF-8 text ({error})") from None
    return parse_rig_config(text, source=str(path))


def parse_rig_config(text: str, *, source: str = "<text>") -> RigConfig:
    """The configuration written in TOML ``text``; ``source`` names it in errors."""
    try:
        document = tomllib.loads(text)
    except ValueError as error:  # TOMLDecodeError, or an integer of over 4300 digits
        raise InputError(f"rig configuration {source}: not valid TOML ({error})") from None
    return config_from_document(document, source=source)


def config_from_document(document: dict[str, Any], *, source: str = "<document>") -> RigConfig:
    """The configuration of a rig file already read as TOML (``document``, as ``tomllib``
    gives it), checked as :func:`parse_rig_config` checks a file; ``source`` names it."""
    reader = _Reader(source)
    sections = {**{key: {} for key in _SCHEMA if key}, **instrument_roles()}
    top = reader.section(document, _SCHEMA[""], "", known=tuple(sections))
    raw_simulation = document.get("simulation", {})
    raw_simulation = raw_simulation if isinstance(raw_simulation, dict) else {}
    instruments, quirks = {}, {}
    for section in instrument_roles():
        if section not in ROLES and section not in document:
            continue  # a plug-in's role this rig does not have
        kind, values = _instrument_section(reader, section, document.get(section, {}))
        instruments[section] = kind.settings(reader, values)
        if kind.simulated_settings is not None:
            label = f"simulation.{section}"
            raw = raw_simulation.get(section, {})
            quirks[section] = kind.simulated_settings(
                reader, reader.section(raw, kind.simulated_schema, label)
            )
    read = {
        key: reader.section(
            document.get(key, {}),
            _SCHEMA[key],
            key,
            known=tuple(quirks) if key == "simulation" else (),
        )
        for key in _SCHEMA
        if key
    }
    others = {key: value for key, value in instruments.items() if key not in ROLES}
    config = RigConfig(
        name=top.get("name", "rig"),
        source=source,
        data_directory=Path(top.get("data_directory", "runs")),
        limits=_limits(reader, read["limits"]),
        **{section: instruments[section] for section in ROLES},
        amplifier_gain=reader.positive("amplifier.gain", read["amplifier"].get("gain", 10.0)),
        simulation=_simulation(reader, read["simulation"], quirks),
        document=document,
        others=others,
    )
    probes = {channel.name for channel in config.daq.channels} - {"excitation"}
    for name, _ in config.simulation.probe_gains:
        if name not in probes:
            raise InputError(
                f"rig configuration {source}: simulation.probe_gains names {name!r}, which is "
                f"not a probe channel ({', '.join(sorted(probes))})"
            )
    return config


def _instrument_section(reader: "_Reader", section: str, raw: Any) -> tuple[InstrumentKind, dict]:
    """The kind an instrument's section names (its ``model``), and the section read by it."""
    model = raw.get("model") if isinstance(raw, dict) else None
    if model is not None and not isinstance(model, str):
        raise reader.fail(f"{section}.model must be text, not {model!r}")
    try:
        kind = instrument_kind(section, model)
    except InputError as error:
        raise reader.fail(str(error)) from None
    values = reader.section(raw, kind.schema, section)
    return kind, {**values, "model": kind.model}


class _Reader:
    """Reads sections of the document against :data:`_SCHEMA`, naming ``source`` in errors."""

    def __init__(self, source: str) -> None:
        self.source = source

    def fail(self, message: str) -> InputError:
        return InputError(f"rig configuration {self.source}: {message}")

    def section(
        self, raw: Any, schema: dict[str, str], label: str, known: tuple[str, ...] = ()
    ) -> dict[str, Any]:
        """The section's values, read against ``schema`` and in SI; unknown keys refused.

        ``label``: how messages name the section ("" for the top level), e.g. with an
        index. ``known``: keys read elsewhere (the top level's sections).
        """
        if not isinstance(raw, dict):
            raise self.fail(f"[{label}] must be a table, not {raw!r}")
        known_keys = set(schema) | set(known)
        unknown = sorted(set(raw) - known_keys)
        if unknown:
            where = f"[{label}]" if label else "the top level"
            raise self.fail(
                f"unknown key {unknown[0]!r} in {where}; known keys: "
                f"{', '.join(sorted(known_keys))}"
            )
        return {
            key: value
            if schema[key] == "list"
            else self.value(_key(label, key), schema[key], value)
            for key, value in raw.items()
            if key in schema and schema[key] != "table"
        }

    def value(self, key: str, kind: str, value: Any) -> Any:
        if kind == "raw":  # the section's kind checks it (a choice of words and numbers)
            return value
        if kind == "bool":
            if not isinstance(value, bool):
                raise self.fail(f"{key} must be true or false, not {value!r}")
            return value
        if kind == "bytes":
            return self.byte_string(key, value)
        if kind in ("byte-strings", "strings"):
            if not isinstance(value, list):
                raise self.fail(f'{key} must be an array of text, e.g. ["?"], not {value!r}')
            items = [self.value(f"{key}[{k}]", "str", item) for k, item in enumerate(value)]
            if kind == "strings":
                return tuple(items)
            return tuple(self.byte_string(f"{key}[{k}]", item) for k, item in enumerate(items))
        if kind == "fault-bits":
            return self.fault_bits(key, value)
        if kind == "gains":
            if not isinstance(value, dict):
                raise self.fail(f"{key} must be a table of channel = gain, e.g. {{ node = 1.1 }}")
            return tuple(
                (name, self.positive(f"{key}.{name}", self.value(f"{key}.{name}", "float", g)))
                for name, g in value.items()
            )
        if kind == "str":
            if not isinstance(value, str):
                raise self.fail(f"{key} must be text, not {value!r}")
            return value
        if kind == "int":
            if isinstance(value, bool) or not isinstance(value, int):
                raise self.fail(f"{key} must be an integer, not {value!r}")
            return value
        if kind == "float":
            if isinstance(value, bool) or not isinstance(value, int | float):
                raise self.fail(f"{key} must be a number, not {value!r}")
            return _finite(self, key, value)
        if isinstance(value, bool) or not isinstance(value, int | float | str):
            raise self.fail(f'{key} must be a quantity such as "10 Hz", not {value!r}')
        if isinstance(value, int | float):
            return _finite(self, key, value)
        try:
            return parse_quantity(value, kind)
        except InputError as error:
            raise self.fail(f"{key}: {error}") from None

    def byte_string(self, key: str, value: Any) -> bytes:
        """Non-empty text of single-byte characters (``"\\r"``, ``">"``) as its bytes."""
        if not isinstance(value, str) or not value:
            raise self.fail(f'{key} must be non-empty text such as "\\r", not {value!r}')
        try:
            return value.encode("latin-1")
        except UnicodeEncodeError:
            raise self.fail(f"{key} {value!r} must be characters of one byte each") from None

    def fault_bits(self, key: str, value: Any) -> tuple[tuple[int, str], ...]:
        """``[[bit, "description"], ...]`` with bits 0-31."""
        shape = f'{key} must be an array of [bit, "description"] pairs, bits 0-31'
        if not isinstance(value, list):
            raise self.fail(f"{shape}, not {value!r}")
        pairs = []
        for pair in value:
            if not (
                isinstance(pair, list)
                and len(pair) == 2
                and isinstance(pair[0], int)
                and not isinstance(pair[0], bool)
                and 0 <= pair[0] <= 31
                and isinstance(pair[1], str)
            ):
                raise self.fail(f"{shape}; {pair!r} is not one")
            pairs.append((pair[0], pair[1]))
        return tuple(pairs)

    def choice(self, key: str, value: Any, choices: tuple[Any, ...]) -> Any:
        if value not in choices:
            shown = ", ".join(_choice_text(choice) for choice in choices)
            raise self.fail(f"{key} {value!r} is not one of {shown}")
        return value

    def positive(self, key: str, value: float) -> float:
        if not value > 0.0:
            raise self.fail(f"{key} {value!r} must be > 0")
        return value


def _key(label: str, key: str) -> str:
    """``key`` as errors name it: ``section.key``, or bare at the top level."""
    return f"{label}.{key}" if label else key


def _choice_text(choice: Any) -> str:
    """A choice as an error shows it: a plain word bare, anything else (``""``, 0) as repr."""
    return choice if isinstance(choice, str) and choice.strip() == choice != "" else repr(choice)


def _finite(reader: _Reader, key: str, value: int | float) -> float:
    """``value`` as a finite float; an integer too large for a float is refused too."""
    try:
        number = float(value)
    except OverflowError:
        raise reader.fail(f"{key} is too large to be a number ({len(str(value))} digits)") from None
    if not math.isfinite(number):
        raise reader.fail(f"{key} {value!r} must be finite")
    return number


def _limits(reader: _Reader, values: dict[str, float]) -> Limits:
    for key, value in values.items():
        reader.positive(f"limits.{key}", value)
        if key not in RATINGS:
            continue
        rating, unit, what = RATINGS[key]
        if value > rating * (1.0 + 1e-12):
            raise reader.fail(
                f"limits.{key} {_shown(value, unit)} is beyond {what}, {_shown(rating, unit)}"
            )
    return Limits(**values)


def _shown(value: float, unit: str) -> str:
    """``value`` in ``unit``, and in degrees too for an angular unit."""
    text = f"{value:.6g} {unit}"
    if unit.startswith("rad"):
        text += f" ({math.degrees(value):.6g} {unit.replace('rad', 'deg', 1)})"
    return text


def _simulation(
    reader: _Reader, values: dict[str, Any], quirks: dict[str, Any]
) -> SimulationConfig:
    """``[simulation]``, with the simulated instruments' ``quirks`` by section."""
    config = SimulationConfig(**values, **quirks)
    if config.speed < 0.0:
        raise reader.fail(
            f"simulation.speed {config.speed!r} must be >= 0 (0: as fast as possible)"
        )
    reader.choice("simulation.link", config.link, LINKS)
    reader.positive("simulation.ring_frequency", config.ring_frequency)
    if not 0.0 < config.point_mass_share <= 1.0:
        raise reader.fail(
            f"simulation.point_mass_share {config.point_mass_share!r} must be in (0, 1]"
        )
    for key in (
        "damping_ratio",
        "probe_noise",
        "point_mass_fraction",
        "seed",
        "operator_response_time",
    ):
        if getattr(config, key) < 0:
            raise reader.fail(f"simulation.{key} {getattr(config, key)!r} must be >= 0")
    return config
