"""Byte simulator of the SRS DS345 function generator on the world's generator.

Follows the driver's :class:`~drivers.srs_ds345.DS345Settings`, so a changed setting
applies to both: commands end with LF (``line.write_terminator``; a CR before it is
dropped), several may share a line separated by ``;``; a query's reply ends with CR LF;
settings are silent. Mnemonics are case-insensitive and take their argument after a
space (``FREQ 10.4``). Units at the wire: Hz, V peak-to-peak (``AMPL 1VP``; ``VR`` V RMS
and ``DB`` dBm into 50 ohm are converted as for a sine), V.

Errors set bits of the standard event register, read (and cleared) by ``*ESR?``: an
unknown or malformed command sets bit 5 (command error); a value outside the settings'
ranges or refused by the world, and what the world does not model (waveforms other than
sine, AM/FM/PM/burst, external or line triggers), set bit 4 (execution error).

Commands: ``*IDN?`` (``StanfordResearchSystems,DS345,<serial>,<version>``), ``*RST``,
``*CLS``, ``*ESR?`` (``*ESR? j``: bit j), ``*STB?`` (bit 0 sweep done, 1 modulation
enabled, 5 an event bit set), ``*TRG``, and setting and query forms of ``FREQ``,
``AMPL`` (reply ``1.234VP``), ``OFFS``, ``FUNC``, ``MENA``, ``MTYP``, ``STFR``, ``SPFR``,
``RATE`` (rounded to two significant digits) and ``TSRC``. A sweep is set on the
world's generator by ``MENA 1`` from MTYP, STFR, SPFR, RATE and TSRC (0 single, waiting
for ``*TRG``; 1 internal, continuous), and set again when one of them changes while on.
"""

import math
from collections.abc import Callable

from drivers.srs_ds345 import AmplitudeUnit, DS345Settings, vpp_of
from drivers.transport import format_fixed
from labgyro.errors import InputError
from sim_backends.serve import LineSimulator, WireError, wire_number
from sim_backends.world import SweepKind, World

#: Standard event register bits.
EXECUTION_ERROR, COMMAND_ERROR = 1 << 4, 1 << 5
#: The ``*IDN?`` reply's maker, serial number and firmware version fields.
MAKER, SERIAL, VERSION = "StanfordResearchSystems", "00000", "sim"
#: Waveform and modulation codes the world models: FUNC sine; MTYP linear and log sweep;
#: TSRC single and internal.
SINE, SWEEPS, TRIGGERS = 0, {0: SweepKind.LINEAR, 1: SweepKind.LOG}, (0, 1)
#: Decimals of the numbers in replies.
REPLY_DECIMALS = 6
#: Sweep set-up after ``*RST``: linear, 1 Hz to 100 Hz, 1 sweep/s, single trigger [unknown].
DEFAULT_SWEEP = {"MTYP": 0, "STFR": 1.0, "SPFR": 100.0, "RATE": 1.0, "TSRC": 0}


class ExecutionError(Exception):
    """A well-formed command the instrument cannot carry out (execution error bit)."""


class DS345Simulator(LineSimulator):
    """The DS345's RS-232 command set on ``world.generator``; :meth:`feed` takes the wire bytes."""

    def __init__(self, world: World, settings: DS345Settings | None = None) -> None:
        self.settings = settings = settings or DS345Settings()
        super().__init__(settings.line.write_terminator[:1])
        self.world = world
        self.generator = world.generator
        self.event_status = 0
        self._reset_state()
        # mnemonic: (setting of the argument text or None, query -> reply text or None)
        self._commands: dict[str, tuple[Callable[[str], None] | None, Callable[[], str] | None]] = {
            "*IDN": (None, lambda: f"{MAKER},{settings.expected_model},{SERIAL},{VERSION}"),
            "*RST": (self._no_argument(self._reset), None),
            "*CLS": (self._no_argument(self._clear), None),
            "*TRG": (self._no_argument(self._world_call(self.generator.trigger)), None),
            "*STB": (None, self._status_byte),
            "FREQ": (self._set_frequency, lambda: self._number(self.generator.frequency)),
            "AMPL": (self._set_amplitude, lambda: self._number(self.generator.amplitude) + "VP"),
            "OFFS": (self._set_offset, lambda: self._number(self.generator.offset)),
            "FUNC": (self._set_function, lambda: str(self._function)),
            "MENA": (self._set_modulation, lambda: str(int(self._modulation))),
            **{name: (self._sweep_setter(name), self._sweep_query(name)) for name in DEFAULT_SWEEP},
        }

    def respond(self, command: bytes) -> bytes:
        """The replies (each ending CR LF) to the ``;``-separated commands of one line."""
        try:
            text = command.decode("ascii")
        except UnicodeDecodeError:
            self.event_status |= COMMAND_ERROR
            return b""
        return b"".join(self._one(part.strip()) for part in text.split(";") if part.strip())

    def _one(self, text: str) -> bytes:
        mnemonic, _, argument = text.partition(" ")
        mnemonic, argument = mnemonic.upper(), argument.strip()
        try:
            if mnemonic == "*ESR?":
                return self._reply(self._read_event_status(argument))
            query = mnemonic.endswith("?")
            setter, getter = self._commands.get(mnemonic.rstrip("?"), (None, None))
            if query and getter is not None and not argument:
                return self._reply(getter())
            if not query and setter is not None:
                setter(argument)
                return b""
            raise WireError(f"{text!r} is not a DS345 command")
        except WireError:
            self.event_status |= COMMAND_ERROR
        except ExecutionError:
            self.event_status |= EXECUTION_ERROR
        return b""

    @staticmethod
    def _reply(text: str) -> bytes:
        return text.encode("ascii") + b"\r\n"

    @staticmethod
    def _number(value: float) -> str:
        return format_fixed(value, REPLY_DECIMALS)

    # -- common commands ------------------------------------------------------------------

    def _read_event_status(self, argument: str) -> str:
        """``*ESR?``: the register, cleared; ``*ESR? j``: bit j, cleared."""
        if not argument:
            status, self.event_status = self.event_status, 0
            return str(status)
        bit = self._integer(argument, "*ESR?", range(8))
        value = self.event_status >> bit & 1
        self.event_status &= ~(1 << bit)
        return str(value)

    def _status_byte(self) -> str:
        sweep_done = self.generator.sweep_done
        return str(int(sweep_done) | int(self._modulation) << 1 | int(bool(self.event_status)) << 5)

    def _clear(self) -> None:
        self.event_status = 0

    def _reset(self) -> None:
        self.generator.safe_state()
        self._reset_state()

    def _reset_state(self) -> None:
        self._function, self._modulation = SINE, False
        self._sweep = dict(DEFAULT_SWEEP)

    # -- output ---------------------------------------------------------------------------

    def _set_frequency(self, argument: str) -> None:
        frequency = wire_number(argument, "FREQ")
        self._within(
            "frequency", frequency, self.settings.min_frequency, self.settings.max_frequency
        )
        self._world_call(self.generator.set_frequency)(frequency)

    def _set_amplitude(self, argument: str) -> None:
        units = {unit.value: unit for unit in AmplitudeUnit}
        unit = units.get(argument[-2:].upper(), AmplitudeUnit.VPP)
        number = argument[:-2] if argument[-2:].upper() in units else argument
        vpp = vpp_of(wire_number(number, "AMPL"), unit)
        settings = self.settings
        self._within("amplitude", vpp, settings.min_amplitude_vpp, settings.max_amplitude_vpp)
        self._within_output(self.generator.offset, vpp)
        self._world_call(self.generator.set_amplitude)(vpp)

    def _set_offset(self, argument: str) -> None:
        offset = wire_number(argument, "OFFS")
        self._within_output(offset, self.generator.amplitude)
        self._world_call(self.generator.set_offset)(offset)

    def _set_function(self, argument: str) -> None:
        function = self._integer(argument, "FUNC", range(6))
        if function != SINE:
            raise ExecutionError(f"FUNC {function}: only the sine is modelled")
        self._function = function

    # -- modulation -----------------------------------------------------------------------

    def _set_modulation(self, argument: str) -> None:
        on = bool(self._integer(argument, "MENA", range(2)))
        if on:
            self._apply_sweep()
        else:
            self.generator.modulation_off()
        self._modulation = on

    def _sweep_setter(self, name: str) -> Callable[[str], None]:
        def set_value(argument: str) -> None:
            if name == "MTYP":
                value: float = self._integer(argument, name, range(6))
            elif name == "TSRC":
                value = self._integer(argument, name, range(5))
            elif name == "RATE":
                value = float(f"{wire_number(argument, name):.2g}")
                low, high = self.settings.min_sweep_rate, self.settings.max_sweep_rate
                self._within("sweep rate", value, low, high)
            else:
                value = wire_number(argument, name)
                low, high = self.settings.min_frequency, self.settings.max_frequency
                self._within(f"sweep {name}", value, low, high)
            previous, self._sweep[name] = self._sweep[name], value
            if self._modulation:
                try:
                    self._apply_sweep()
                except ExecutionError:
                    self._sweep[name] = previous
                    raise

        return set_value

    def _sweep_query(self, name: str) -> Callable[[], str]:
        return lambda: self._number(self._sweep[name])

    def _apply_sweep(self) -> None:
        sweep = self._sweep
        if sweep["MTYP"] not in SWEEPS:
            raise ExecutionError(f"MTYP {sweep['MTYP']}: only linear and log sweeps are modelled")
        if sweep["TSRC"] not in TRIGGERS:
            raise ExecutionError(f"TSRC {sweep['TSRC']}: only single and internal triggers")
        self._world_call(self.generator.set_sweep)(
            SWEEPS[sweep["MTYP"]],
            sweep["STFR"],
            sweep["SPFR"],
            sweep["RATE"],
            continuous=sweep["TSRC"] == 1,
        )

    # -- checks ---------------------------------------------------------------------------

    @staticmethod
    def _no_argument(action: Callable[[], None]) -> Callable[[str], None]:
        def call(argument: str) -> None:
            if argument:
                raise WireError(f"unexpected argument {argument!r}")
            action()

        return call

    @staticmethod
    def _world_call(action: Callable[..., None]) -> Callable[..., None]:
        """``action`` with the world's refusal (InputError) as an execution error."""

        def call(*args: object, **kwargs: object) -> None:
            try:
                action(*args, **kwargs)
            except InputError as error:
                raise ExecutionError(str(error)) from None

        return call

    @staticmethod
    def _integer(argument: str, mnemonic: str, allowed: range) -> int:
        value = wire_number(argument, mnemonic)
        if value != int(value):
            raise WireError(f"{mnemonic} {argument}: an integer is needed")
        if int(value) not in allowed:
            raise ExecutionError(
                f"{mnemonic} {argument}: not in {allowed.start}-{allowed.stop - 1}"
            )
        return int(value)

    @staticmethod
    def _within(label: str, value: float, low: float, high: float) -> None:
        if not low <= value <= high:
            raise ExecutionError(f"{label} {value!r} is not in [{low:g}, {high:g}]")

    def _within_output(self, offset: float, vpp: float) -> None:
        limit = self.settings.max_output
        if not (math.isfinite(offset) and abs(offset) + vpp / 2.0 <= limit):
            raise ExecutionError(f"offset {offset!r} V with {vpp!r} Vpp exceeds {limit:g} V")
