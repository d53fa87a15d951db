"""Byte simulator of the SRS DS345 function generator, written from INSTRUMENTS.md.

Framing, identity and ranges are :class:`~sim_backends.config.DS345Wire`'s: a command
ends with LF or CR (RS-232, the DS360's manual; nothing runs before one arrives), several
may share a line separated by ``;``; each query's reply ends with CR, one reply per
query of the line; settings are silent. Mnemonics are case-insensitive [the DS360's
manual] and the argument follows after an optional space [unknown].
Numbers are taken in every decimal form (``10.4``, ``10.400000``, ``1.000000e+03``) and
replied with ``reply_decimals`` decimals. Units at the wire: Hz, deg, V; amplitudes
``VP`` (V peak-to-peak), ``VR`` (V RMS) and ``DB`` (dBm into 50 ohm), converted as for
a sine whatever the waveform [unknown]; a bare ``AMPL x`` is in VP [unknown].

Status [manual, IEEE 488.2]: ``*ESE`` enables standard events into the status byte's
bit 5, ``*SRE`` the status byte's bits into bit 6 (RQS/MSS), ``DENA`` the DDS status
register (``STAT?``, always 0 here) into bit 3; ``*PSC`` is stored (there is no power cycle).
Errors set bits of the standard event register, read (and cleared) by ``*ESR?``: a
command INSTRUMENTS.md does not list, a query or setting form it lacks, or a malformed
argument set bit 5 (command error); a value outside the ranges, or what the world does
not model (see :meth:`DS345Simulator._sweep_mode`), set bit 4 (execution error) and
change nothing.

The world models the sine only: FUNC, PHSE, PCLR and INVT are stored and reported, and
the world's output stays the sine at its own phase. ``MENA 1`` sets the world's sweep
from MTYP (0 linear, 1 log), STFR, SPFR, RATE, MDWF and TSRC, and sets it again when one
of them changes while on: MDWF 0 (single sweep) with TSRC 0 waits for ``*TRG`` and
sweeps once; MDWF 0 with TSRC 1 and MDWF 1 (ramp) repeat the sweep back to back at RATE
(TRAT is stored, not used).
"""

import contextlib
import math
import re
from collections.abc import Callable, Iterator
from dataclasses import fields, replace

from labgyro.errors import InputError
from sim_backends.config import DS345Setup, DS345Wire
from sim_backends.serve import LineSimulator, WireError, wire_number
from sim_backends.world import SweepKind, World

#: Standard event register bits: execution error, command error [the DS360's, by analogy].
EXECUTION_ERROR, COMMAND_ERROR = 1 << 4, 1 << 5
#: Serial-poll status byte bits [manual]: sweep done, modulation enabled, ESB, RQS.
SWEEP_DONE, MODULATION_ENABLED = 1 << 0, 1 << 1
EVENT_SUMMARY, SERVICE_REQUEST = 1 << 5, 1 << 6
#: Peak-to-peak over RMS volts of a sine; the load of the dBm unit, ohm.
SINE_CREST, LOAD_OHM = 2.0 * math.sqrt(2.0), 50.0
UNITS = ("VP", "VR", "DB")
#: ``*SAV`` / ``*RCL`` locations.
LOCATIONS = range(10)
#: MTYP codes of the world's sweeps; MDWF single sweep and ramp; TSRC single and internal.
SWEEP_KINDS = {0: SweepKind.LINEAR, 1: SweepKind.LOG}
SINGLE_SWEEP, RAMP = 0, 1
SINGLE_TRIGGER, INTERNAL_TRIGGER = 0, 1
#: The set-up fields the world's sweep is made of.
SWEEP_FIELDS = (
    "modulation_type",
    "modulation_waveform",
    "sweep_start",
    "sweep_stop",
    "sweep_rate",
    "trigger_source",
)
#: Mnemonic (``*`` and letters), query mark, argument.
_COMMAND = re.compile(r"(\*?[A-Z]+)(\?)?\s*(.*)", re.DOTALL)

Setter = Callable[[str], None]
Query = Callable[[str], str]


class ExecutionError(Exception):
    """A well-formed command the instrument cannot carry out (execution error bit)."""


def vpp_of(value: float, unit: str) -> float:
    """A sine's amplitude ``value`` in ``unit`` (VP, VR, DB) as volts peak-to-peak."""
    if unit == "VP":
        return value
    if unit == "VR":
        return value * SINE_CREST
    try:
        return SINE_CREST * math.sqrt(1e-3 * LOAD_OHM) * 10.0 ** (value / 20.0)
    except OverflowError:
        return math.inf


def in_unit(vpp: float, unit: str) -> float:
    """A sine's amplitude of ``vpp`` volts peak-to-peak in ``unit`` (VP, VR, DB)."""
    if unit == "VP":
        return vpp
    if unit == "VR":
        return vpp / SINE_CREST
    return 20.0 * math.log10(vpp / SINE_CREST / math.sqrt(1e-3 * LOAD_OHM))


@contextlib.contextmanager
def _world_refusal() -> Iterator[None]:
    """The world's refusal (InputError) as an execution error."""
    try:
        yield
    except InputError as error:
        raise ExecutionError(str(error)) from None


class DS345Simulator(LineSimulator):
    """The DS345's RS-232 command set on ``world.generator``; :meth:`feed` takes the wire bytes.

    The output (frequency, amplitude, offset, sweep on or off) is read from the world,
    the rest of the set-up is kept here; it starts as ``wire.reset`` with the world's output.
    """

    def __init__(self, world: World, wire: DS345Wire | None = None) -> None:
        self.wire = wire = wire or DS345Wire()
        super().__init__(wire.terminators)
        self.frame_bytes = wire.reply_terminator
        self.world = world
        self.event_status = 0
        #: The status enables and the controls of unknown meaning, by mnemonic.
        self.registers = {"*ESE": wire.event_enable, "*SRE": 0, "*PSC": 1, "DENA": 0}
        self.registers |= {"ATTL": 0, "AECL": 0}
        self._setup = wire.reset
        self._saved: dict[int, DS345Setup] = {}
        frequencies = (wire.min_frequency, wire.max_frequency)
        rates = (wire.min_rate, wire.max_rate)
        self._ranges = {
            "frequency": frequencies,
            "sweep_start": frequencies,
            "sweep_stop": frequencies,
            "amplitude_vpp": (wire.min_amplitude_vpp, wire.max_amplitude_vpp),
            "phase": (0.0, wire.max_phase),
            "sweep_rate": rates,
            "trigger_rate": rates,
            "am_depth": (wire.min_am_depth, 100.0),
            "fm_span": (0.0, wire.max_fm_span),
            "pm_span": (0.0, wire.max_pm_span),
        }
        numbers = {
            "FREQ": "frequency",
            "OFFS": "offset",
            "PHSE": "phase",
            "STFR": "sweep_start",
            "SPFR": "sweep_stop",
            "TRAT": "trigger_rate",
            "DPTH": "am_depth",
            "FDEV": "fm_span",
            "PDEV": "pm_span",
        }
        #: Registers and their number of values (``*ESE`` 0-255 ...) [IEEE 488.2; ATTL and
        #: AECL unknown: 0 or 1].
        registers = {"*ESE": 256, "*SRE": 256, "*PSC": 2, "DENA": 256, "ATTL": 2, "AECL": 2}
        choices = {
            "FUNC": ("function", 6),
            "INVT": ("inverted", 2),
            "MENA": ("modulation", 2),
            "MTYP": ("modulation_type", 6),
            "MDWF": ("modulation_waveform", 7),
            "TSRC": ("trigger_source", 5),
        }
        # mnemonic: (setting of the argument text or None, query of the argument or None)
        self._commands: dict[str, tuple[Setter | None, Query | None]] = {
            **{m: (self._number(m, name), self._field(name)) for m, name in numbers.items()},
            **{
                m: (self._choice(m, name, count), self._field(name))
                for m, (name, count) in choices.items()
            },
            **{
                m: (self._set_register(m, count), self._register_value(m))
                for m, count in registers.items()
            },
            "BCNT": (self._set_burst_count, self._field("burst_count")),
            "AMPL": (self._set_amplitude, self._amplitude),
            "RATE": (self._set_rate, self._field("sweep_rate")),
            "SPCF": (self._set_centre, self._plain(lambda s: (s.sweep_start + s.sweep_stop) / 2)),
            "SPAN": (self._set_span, self._plain(lambda s: s.sweep_stop - s.sweep_start)),
            "PCLR": (self._bare(lambda: self._change(phase=0.0)), None),
            "*TRG": (self._bare(self._trigger), None),
            "*RST": (self._bare(lambda: self._become(wire.reset)), None),
            "*CLS": (self._bare(self._clear), None),
            "*SAV": (self._save, None),
            "*RCL": (self._recall, None),
            "*IDN": (None, self._plain(lambda _: wire.identity)),
            "*OPC": (None, self._plain(lambda _: 1)),
            "*TST": (None, self._plain(lambda _: 0)),
            "*CAL": (None, self._plain(lambda _: 0)),
            "*ESR": (None, self._event_status),
            "*STB": (None, self._register("*STB?", self._status_byte)),
            "STAT": (None, self._register("STAT?", lambda: 0)),
        }

    def respond(self, command: bytes) -> bytes:
        """The replies to the ``;``-separated commands of one line, each ending with CR."""
        try:
            text = command.decode("ascii")
        except UnicodeDecodeError:
            self.event_status |= COMMAND_ERROR
            return b""
        parts = (part.strip() for part in text.split(self.wire.separator))
        return b"".join(self._one(part) for part in parts if part)

    def _one(self, text: str) -> bytes:
        try:
            match = _COMMAND.fullmatch(text.upper())
            if match is None:
                raise WireError(f"{text!r} is not a DS345 command")
            mnemonic, query, argument = match.groups()
            setter, getter = self._commands.get(mnemonic, (None, None))
            if query and getter is not None:
                return getter(argument.strip()).encode("ascii") + self.wire.reply_terminator
            if not query and setter is not None:
                setter(argument.strip())
                return b""
            raise WireError(f"{text!r} is not a DS345 command")
        except WireError:
            self.event_status |= COMMAND_ERROR
        except ExecutionError:
            self.event_status |= EXECUTION_ERROR
        return b""

    # -- the set-up -----------------------------------------------------------------------

    def _current(self) -> DS345Setup:
        """The set-up with the world's output in it."""
        generator = self.world.generator
        return replace(
            self._setup,
            frequency=generator.frequency,
            amplitude_vpp=generator.amplitude,
            offset=generator.offset,
            modulation=int(generator.sweep is not None),
        )

    def _change(self, **values: object) -> None:
        self._become(replace(self._current(), **values))

    def _become(self, new: DS345Setup) -> None:
        """Check the changed values of ``new``, then set the world's output and sweep to it."""
        old, wire = self._current(), self.wire
        changed = {f.name for f in fields(new) if getattr(new, f.name) != getattr(old, f.name)}
        for name in changed & self._ranges.keys():
            if name == "amplitude_vpp" and new.amplitude_vpp == 0.0 and wire.zero_amplitude_allowed:
                continue
            self._within(name, getattr(new, name), *self._ranges[name])
        if changed & {"amplitude_vpp", "offset"}:
            self._within_output(new.offset, new.amplitude_vpp)
        sweep = self._sweep_mode(new) if new.modulation else None
        generator = self.world.generator
        with _world_refusal():
            if "frequency" in changed:
                generator.set_frequency(new.frequency)
            if "amplitude_vpp" in changed:
                generator.set_amplitude(new.amplitude_vpp)
            if "offset" in changed:
                generator.set_offset(new.offset)
            if sweep is not None and changed & {"modulation", *SWEEP_FIELDS}:
                kind, continuous = sweep
                start, stop, rate = new.sweep_start, new.sweep_stop, new.sweep_rate
                generator.set_sweep(kind, start, stop, rate, continuous=continuous)
            elif sweep is None and old.modulation:
                generator.modulation_off()
        self._setup = new

    @staticmethod
    def _sweep_mode(setup: DS345Setup) -> tuple[SweepKind, bool]:
        """The world's sweep kind and whether it repeats; ExecutionError if not modelled.

        Modelled: MTYP 0 or 1, with MDWF 1 (ramp: repeating at RATE), or MDWF 0 (single
        sweep) with TSRC 0 (each ``*TRG`` runs one) or TSRC 1 (internal: repeating at
        RATE, as if triggered at the sweep rate). Not modelled: AM, FM, PM, burst, the
        other modulation waveforms, external and line triggers of a single sweep.
        """
        if setup.modulation_type not in SWEEP_KINDS:
            raise ExecutionError(f"MTYP {setup.modulation_type}: only sweeps are modelled")
        waveform, source = setup.modulation_waveform, setup.trigger_source
        if waveform == RAMP:
            return SWEEP_KINDS[setup.modulation_type], True
        if waveform == SINGLE_SWEEP and source in (SINGLE_TRIGGER, INTERNAL_TRIGGER):
            return SWEEP_KINDS[setup.modulation_type], source == INTERNAL_TRIGGER
        raise ExecutionError(
            f"MDWF {waveform} with TSRC {source}: only a single sweep (single or internal "
            "trigger) and a ramp are modelled"
        )

    # -- settings -------------------------------------------------------------------------

    def _number(self, mnemonic: str, name: str) -> Setter:
        return lambda argument: self._change(**{name: wire_number(argument, mnemonic)})

    def _choice(self, mnemonic: str, name: str, count: int) -> Setter:
        return lambda argument: self._change(**{name: self._integer(argument, mnemonic, count)})

    def _set_amplitude(self, argument: str) -> None:
        """``AMPL x`` with an optional unit VP, VR or DB; a plain ``AMPL?`` replies in it."""
        unit = argument[-2:] if argument[-2:] in UNITS else "VP"
        number = argument[:-2] if argument[-2:] in UNITS else argument
        self._change(amplitude_vpp=vpp_of(wire_number(number, "AMPL"), unit), amplitude_unit=unit)

    def _set_rate(self, argument: str) -> None:
        """``RATE x``, Hz, rounded to two significant digits."""
        self._change(sweep_rate=float(f"{wire_number(argument, 'RATE'):.2g}"))

    def _set_centre(self, argument: str) -> None:
        """``SPCF x``, Hz: the span kept, start and stop moved."""
        centre, setup = wire_number(argument, "SPCF"), self._current()
        half = (setup.sweep_stop - setup.sweep_start) / 2
        self._change(sweep_start=centre - half, sweep_stop=centre + half)

    def _set_span(self, argument: str) -> None:
        """``SPAN x``, Hz (negative: downwards): the centre kept, start and stop moved."""
        span, setup = wire_number(argument, "SPAN"), self._current()
        centre = (setup.sweep_start + setup.sweep_stop) / 2
        self._change(sweep_start=centre - span / 2, sweep_stop=centre + span / 2)

    def _set_burst_count(self, argument: str) -> None:
        """``BCNT i``: cycles per burst, 1 to ``wire.max_burst_count``."""
        count = self._integer(argument, "BCNT", self.wire.max_burst_count + 1)
        if count < 1:
            raise ExecutionError(f"BCNT {argument}: not in 1-{self.wire.max_burst_count}")
        self._change(burst_count=count)

    def _set_register(self, mnemonic: str, count: int) -> Setter:
        def set_register(argument: str) -> None:
            self.registers[mnemonic] = self._integer(argument, mnemonic, count)

        return set_register

    def _trigger(self) -> None:
        with _world_refusal():
            self.world.generator.trigger()

    def _clear(self) -> None:
        self.event_status = 0

    def _save(self, argument: str) -> None:
        self._saved[self._integer(argument, "*SAV", len(LOCATIONS))] = self._current()

    def _recall(self, argument: str) -> None:
        """``*RCL n``: the set-up saved in n (a location never saved holds ``*RST``'s [unknown])."""
        location = self._integer(argument, "*RCL", len(LOCATIONS))
        self._become(self._saved.get(location, self.wire.reset))

    # -- queries --------------------------------------------------------------------------

    def _text(self, value: object) -> str:
        if isinstance(value, float):
            decimals = self.wire.reply_decimals
            return f"{round(value, decimals) + 0.0:.{decimals}f}"
        return str(value)

    def _plain(self, read: Callable[[DS345Setup], object]) -> Query:
        def query(argument: str) -> str:
            if argument:
                raise WireError(f"unexpected argument {argument!r}")
            return self._text(read(self._current()))

        return query

    def _field(self, name: str) -> Query:
        return self._plain(lambda setup: getattr(setup, name))

    def _amplitude(self, argument: str) -> str:
        """``AMPL?`` in the unit last set, ``AMPL? VP|VR|DB`` in that one, the unit appended."""
        unit = argument or self._setup.amplitude_unit
        if unit not in UNITS:
            raise WireError(f"AMPL? {argument}: the unit must be VP, VR or DB")
        return self._text(in_unit(self._current().amplitude_vpp, unit)) + unit

    def _event_status(self, argument: str) -> str:
        """``*ESR?``: the register, cleared; ``*ESR? j``: bit j, cleared."""
        if not argument:
            status, self.event_status = self.event_status, 0
            return str(status)
        bit = self._integer(argument, "*ESR?", 8)
        value = self.event_status >> bit & 1
        self.event_status &= ~(1 << bit)
        return str(value)

    def _register(self, mnemonic: str, read: Callable[[], int]) -> Query:
        """The register ``read`` gives, or its bit j with an argument j."""

        def query(argument: str) -> str:
            if not argument:
                return str(read())
            return str(read() >> self._integer(argument, mnemonic, 8) & 1)

        return query

    def _register_value(self, mnemonic: str) -> Query:
        return self._plain(lambda _: self.registers[mnemonic])

    def _status_byte(self) -> int:
        """Bits 0 sweep done, 1 modulation enabled, 3 an enabled DDS status bit (``DENA``;
        ``STAT?`` is 0: never), 5 an event bit enabled by ``*ESE``, 6 a bit enabled by
        ``*SRE``; 2 user SRQ, 4 message available and 7 no command are never set [unknown]."""
        generator, registers = self.world.generator, self.registers
        byte = (
            SWEEP_DONE * generator.sweep_done
            | MODULATION_ENABLED * (generator.sweep is not None)
            | EVENT_SUMMARY * bool(self.event_status & registers["*ESE"])
        )
        return byte | SERVICE_REQUEST * bool(byte & registers["*SRE"])

    # -- checks ---------------------------------------------------------------------------

    @staticmethod
    def _bare(action: Callable[[], None]) -> Setter:
        def call(argument: str) -> None:
            if argument:
                raise WireError(f"unexpected argument {argument!r}")
            action()

        return call

    @staticmethod
    def _integer(argument: str, mnemonic: str, count: int) -> int:
        """An integer in 0 to count - 1; WireError if not an integer, ExecutionError if not in."""
        value = wire_number(argument, mnemonic)
        if not value.is_integer():
            raise WireError(f"{mnemonic} {argument}: an integer is needed")
        if not 0 <= value < count:
            raise ExecutionError(f"{mnemonic} {argument}: not in 0-{count - 1}")
        return int(value)

    @staticmethod
    def _within(name: str, value: float, low: float, high: float) -> None:
        if not low <= value <= high:
            raise ExecutionError(f"{name} {value!r} is not in [{low:g}, {high:g}]")

    def _within_output(self, offset: float, vpp: float) -> None:
        limit = self.wire.max_output
        if not (math.isfinite(offset) and abs(offset) + vpp / 2.0 <= limit):
            raise ExecutionError(f"offset {offset!r} V with {vpp!r} Vpp exceeds {limit:g} V")
