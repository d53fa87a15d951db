"""What an instrument kind declares, in one place, and the roles it can fill.

An :class:`InstrumentKind` is one model of instrument: the role it fills on the rig, its
rig-file section (keys, how each is read, and its validation), its hardware and
simulated factories, the byte simulator served for it on the simulated rig, its
read-only bring-up check, and its place in the safe-state order. The rig, the rig file's
parser and ``labgyro rig check`` know instruments only through their kinds
(:mod:`labgyro.instruments`), so a new model is one module and its tests.
"""

import time
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING, Any

from drivers.interfaces import DAQ, FunctionGenerator, RateTable, Shaker

if TYPE_CHECKING:
    from drivers.interfaces import LinkEvent
    from drivers.transport import Exchange
    from labgyro.operator import Prompt
    from labgyro.rig_config import RigConfig


@dataclass(frozen=True)
class Role:
    """A place on the rig an instrument fills.

    Attributes:
        name: the role's name in reports and ``labgyro run --json`` (``rate_table``).
        section: its rig-file table and the Rig's attribute (``table``).
        label: how a person calls it (``rate table``).
        interface: the drivers.interfaces type its instruments implement.
        energising: the interface's commands that can move or energise something: STOP's
            latch refuses them before a byte is sent.
        default_model: the model of a rig-file section that names none.
    """

    name: str
    section: str
    label: str
    interface: type
    energising: tuple[str, ...]
    default_model: str


#: The rig's four roles, by section, in the order the safe state reaches them.
ROLES: dict[str, Role] = {
    role.section: role
    for role in (
        Role(
            "rate_table",
            "table",
            "rate table",
            RateTable,
            ("servo_on", "set_profile_velocity", "jog", "move_relative", "move_absolute", "home"),
            "aerosmith-1291br",
        ),
        Role(
            "generator",
            "generator",
            "generator",
            FunctionGenerator,
            (
                "sine",
                "retune",
                "set_amplitude",
                "set_offset",
                "set_function",
                "linear_sweep",
                "log_sweep",
                "trigger",
                "reset",
            ),
            "ds345",
        ),
        Role("shaker", "shaker", "shaker", Shaker, ("white_noise", "sine"), "kcf-pa5100"),
        Role("daq", "daq", "DAQ", DAQ, (), "ni-daqmx"),
    )
}


@dataclass(frozen=True)
class SerialPortConfig:
    """A serial instrument's rig-file section: its model, backend and, on hardware, its port.

    Attributes:
        model: the instrument kind (``labgyro rig models`` lists them).
        backend: ``hardware`` or ``simulated``.
        port: port name or URL (``COM3``, ``/dev/ttyUSB0``, ``socket://host:port``, or a
            VISA resource such as ``GPIB0::19::INSTR`` with the ``visa`` extra).
        baudrate: bits per second.
        timeout: reply timeout, s.
    """

    model: str = ""
    backend: str = "simulated"
    port: str = ""
    baudrate: int = 9600
    timeout: float = 1.0


#: The rig-file keys of every serial instrument, and how each is read.
SERIAL_SCHEMA = {
    "model": "str",
    "backend": "str",
    "port": "str",
    "baudrate": "int",
    "timeout": "time",
}
SERIAL_BACKENDS = ("hardware", "simulated")


def with_port(
    settings: Any, config: SerialPortConfig, section: str, framing: dict[str, str], **line: Any
) -> Any:
    """Driver ``settings`` with the rig file's baud rate, timeout and framing (``line``).

    ``framing``: the rig-file key of each framing field of ``line``, named by timeouts.
    """
    keys = ", ".join(("baudrate", *(framing[name] for name in line)))
    line_settings = replace(
        settings.line,
        baudrate=config.baudrate,
        timeout=config.timeout,
        framing_keys=f"[{section}] {keys} in the rig file",
        **line,
    )
    return replace(settings, line=line_settings)


def check_serial(reader: Any, section: str, config: SerialPortConfig) -> None:
    """The checks every serial section passes: its backend, baud rate and timeout."""
    reader.choice(f"{section}.backend", config.backend, SERIAL_BACKENDS)
    reader.positive(f"{section}.baudrate", config.baudrate)
    reader.positive(f"{section}.timeout", config.timeout)
    if config.backend == "hardware" and not config.port:
        raise reader.fail(f"{section}.port is needed on hardware")


@dataclass(frozen=True)
class Wiring:
    """What a factory is given besides the rig file.

    Attributes:
        port: where a serial instrument answers: the rig file's port on hardware, the
            served simulator's address on the simulated rig.
        clock: the rig's time, s (exchange timestamps).
        on_exchange, on_link: a serial transport's listeners (the rig's event log).
        nidaqmx: the nidaqmx library for DAQmx instruments (None: the installed one).
        ask: shows an operator a prompt (an instrument set by hand), True once done.
    """

    port: str = ""
    clock: Callable[[], float] = time.time
    on_exchange: "Callable[[Exchange], None] | None" = None
    on_link: "Callable[[LinkEvent], None] | None" = None
    nidaqmx: Any = None
    ask: "Callable[[Prompt], bool] | None" = None


Factory = Callable[["RigConfig", Wiring], Any]


def open_serial(driver: Any, settings: Any, wiring: Wiring) -> Any:
    """``driver.open`` on ``wiring.port`` with ``settings`` and the wiring's clock and listeners.

    CommunicationError when the port cannot be opened (a driver may also check the
    instrument's identity there).
    """
    return driver.open(
        wiring.port,
        settings,
        clock=wiring.clock,
        on_exchange=wiring.on_exchange,
        on_link=wiring.on_link,
    )


@dataclass(frozen=True)
class InstrumentKind:
    """One model of instrument, everything the rig needs to know of it.

    Attributes:
        model: its rig-file name (``[generator] model = "keysight-33500"``).
        role: the section of the role it fills (a key of :data:`ROLES`, or its own
            :attr:`new_role`).
        title: the instrument's make and model as a person reads it (``SRS DS345``).
        schema: its rig-file section's keys and how each is read (a unit kind, or one of
            str, int, float, bool, bytes, byte-strings, strings, fault-bits).
        settings: ``(reader, values) -> config``: the section's values (read, SI) into its
            configuration object, validated; errors through ``reader.fail``.
        hardware: opens the real instrument.
        simulated: opens it on the simulated rig (the same driver on a simulator).
        simulator: ``(world, config) -> LineSimulator``: the byte simulator served for it
            on the simulated rig (serial instruments), or None.
        simulated_schema, simulated_settings: its simulator's own quirks, the
            ``[simulation.<section>]`` table, as :attr:`schema` and :attr:`settings`.
        world: ``config -> dict`` of the world's settings it decides (the generator's
            floor and largest output), or None.
        check: ``(instrument, config, check, quiet)``: its read-only bring-up for
            ``labgyro rig check``, or None (reported as not tested).
        safe_order: where the safe state reaches it, lowest first (the table is 0).
        new_role: the :class:`Role` it brings when it fills none of the four.
    """

    model: str
    role: str
    title: str
    schema: dict[str, str]
    settings: Callable[[Any, dict[str, Any]], Any]
    hardware: Factory
    simulated: Factory
    simulator: Callable[[Any, "RigConfig"], Any] | None = None
    simulated_schema: dict[str, str] = field(default_factory=dict)
    simulated_settings: Callable[[Any, dict[str, Any]], Any] | None = None
    world: Callable[["RigConfig"], dict[str, Any]] | None = None
    check: Callable[..., None] | None = None
    safe_order: int = 100
    new_role: Role | None = None

    @property
    def serial(self) -> bool:
        """Whether it talks over a serial line (a byte simulator serves it when simulated)."""
        return self.simulator is not None
