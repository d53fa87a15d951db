"""The SRS DS345 function generator: its rig-file ``[generator]``, driver and simulator.

The driver's guesses (its amplitude floor, whether 0 V is taken, its terminators) are
keys of ``[generator]``; the simulator's own are ``[simulation.generator]``.
"""

import math
from dataclasses import asdict, dataclass, replace
from typing import TYPE_CHECKING, Any

from labgyro.instruments.base import (
    SERIAL_SCHEMA,
    InstrumentKind,
    SerialPortConfig,
    Wiring,
    check_serial,
    open_serial,
    with_port,
)

if TYPE_CHECKING:
    from drivers.srs_ds345 import DS345Settings
    from labgyro.rig_config import RigConfig

MODEL = "ds345"


@dataclass(frozen=True)
class GeneratorConfig(SerialPortConfig):
    """The DS345: its port, and its driver's guesses about it.

    Attributes:
        terminator: ends every command: LF.
        reply_terminators: a reply ends at the first of these: CR or LF.
        expected_model: the model field of the ``*IDN?`` reply.
        min_amplitude: the amplitude floor, V peak-to-peak (the safe state's amplitude).
        zero_output_allowed: the safe state sends ``AMPL 0VP`` instead of the floor.
        max_output: largest |offset| + amplitude / 2, V.
    """

    model: str = MODEL
    terminator: bytes = b"\n"
    reply_terminators: tuple[bytes, ...] = (b"\r", b"\n")
    expected_model: str = "DS345"
    min_amplitude: float = 0.01
    zero_output_allowed: bool = False
    max_output: float = 5.0


@dataclass(frozen=True)
class SimulatedGeneratorConfig:
    """The simulated DS345's own quirks, independent of the driver's guesses.

    Attributes:
        terminators: a command it takes ends at any of these (RS-232: LF or CR).
        reply_terminator: ends each of its replies (RS-232: CR; GPIB: LF).
        identity: its ``*IDN?`` reply.
        min_amplitude: its amplitude floor, V peak-to-peak.
        zero_amplitude_allowed: takes ``AMPL 0VP``.
        max_output: its largest |offset| + amplitude / 2, V.
        min_am_depth: its smallest ``DPTH``, % (up to 100).
        max_fm_span: its largest ``FDEV``, Hz.
        max_pm_span: its largest ``PDEV``, rad.
        max_burst_count: its largest ``BCNT``.
    """

    terminators: tuple[bytes, ...] = (b"\n", b"\r")
    reply_terminator: bytes = b"\r"
    identity: str = "StanfordResearchSystems,DS345,00000,sim"
    min_amplitude: float = 0.01
    zero_amplitude_allowed: bool = False
    max_output: float = 5.0
    min_am_depth: float = -100.0
    max_fm_span: float = 30.2e6
    max_pm_span: float = math.radians(7199.999)
    max_burst_count: int = 30000


SCHEMA = {
    **SERIAL_SCHEMA,
    "terminator": "bytes",
    "reply_terminators": "byte-strings",
    "expected_model": "str",
    "min_amplitude": "voltage",
    "zero_output_allowed": "bool",
    "max_output": "voltage",
}
SIMULATED_SCHEMA = {
    "terminators": "byte-strings",
    "reply_terminator": "bytes",
    "identity": "str",
    "min_amplitude": "voltage",
    "zero_amplitude_allowed": "bool",
    "max_output": "voltage",
    "min_am_depth": "float",
    "max_fm_span": "frequency",
    "max_pm_span": "angle",
    "max_burst_count": "int",
}


def generator_config(reader: Any, values: dict[str, Any]) -> GeneratorConfig:
    """``[generator]`` read and validated."""
    config = GeneratorConfig(**values)
    check_serial(reader, "generator", config)
    if not config.reply_terminators:
        raise reader.fail("generator.reply_terminators must name at least one terminator")
    reader.positive("generator.min_amplitude", config.min_amplitude)
    reader.positive("generator.max_output", config.max_output)
    return config


def simulated_generator_config(reader: Any, values: dict[str, Any]) -> SimulatedGeneratorConfig:
    """``[simulation.generator]`` read and validated."""
    config = SimulatedGeneratorConfig(**values)
    if not config.terminators:
        raise reader.fail("simulation.generator.terminators must name at least one terminator")
    reader.positive("simulation.generator.min_amplitude", config.min_amplitude)
    reader.positive("simulation.generator.max_output", config.max_output)
    if not -100.0 <= config.min_am_depth <= 100.0:
        raise reader.fail(
            f"simulation.generator.min_am_depth {config.min_am_depth!r} must be in -100 to 100 %"
        )
    reader.positive("simulation.generator.max_fm_span", config.max_fm_span)
    reader.positive("simulation.generator.max_pm_span", config.max_pm_span)
    reader.positive("simulation.generator.max_burst_count", config.max_burst_count)
    return config


def ds345_settings(config: "RigConfig") -> "DS345Settings":
    """The DS345 driver's settings from the rig file's [generator] and [limits]."""
    from drivers.srs_ds345 import DS345Settings

    generator = config.generator
    return replace(
        with_port(
            DS345Settings(),
            generator,
            "generator",
            {"write_terminator": "terminator", "read_terminators": "reply_terminators"},
            write_terminator=generator.terminator,
            read_terminators=generator.reply_terminators,
        ),
        expected_model=generator.expected_model,
        min_amplitude_vpp=generator.min_amplitude,
        zero_output_allowed=generator.zero_output_allowed,
        max_output=generator.max_output,
        max_amplitude_vpp=config.limits.max_excitation_vpp,
        max_frequency=config.limits.max_excitation_frequency,
    )


def open_generator(config: "RigConfig", wiring: Wiring) -> Any:
    """The DS345 driver on ``wiring.port`` (CommunicationError if it cannot be opened)."""
    from drivers.srs_ds345 import DS345

    return open_serial(DS345, ds345_settings(config), wiring)


def generator_simulator(world: Any, config: "RigConfig") -> Any:
    """The DS345's byte simulator on ``world``, with ``[simulation.generator]``'s quirks."""
    from sim_backends.config import DS345Wire
    from sim_backends.ds345_sim import DS345Simulator

    quirks = asdict(config.simulation.generator)
    quirks["min_amplitude_vpp"] = quirks.pop("min_amplitude")
    quirks["max_pm_span"] = math.degrees(quirks["max_pm_span"])
    return DS345Simulator(world, DS345Wire(**quirks))


def world_generator(config: "RigConfig") -> dict[str, Any]:
    """The world's generator limits: the simulated DS345's floor and largest output."""
    quirks = config.simulation.generator
    floor = 0.0 if quirks.zero_amplitude_allowed else quirks.min_amplitude
    return {"min_amplitude": floor, "max_offset": quirks.max_output}


def check_generator(instrument: Any, config: "RigConfig", check: Any, quiet: float) -> None:
    """``labgyro rig check``'s queries of the DS345 (:mod:`labgyro.bringup.generator`)."""
    from labgyro.bringup.generator import check_generator

    check_generator(instrument, config=config, check=check, quiet=quiet)


KIND = InstrumentKind(
    model=MODEL,
    role="generator",
    title="SRS DS345",
    schema=SCHEMA,
    settings=generator_config,
    hardware=open_generator,
    simulated=open_generator,
    simulator=generator_simulator,
    simulated_schema=SIMULATED_SCHEMA,
    simulated_settings=simulated_generator_config,
    world=world_generator,
    check=check_generator,
    safe_order=1,
)
