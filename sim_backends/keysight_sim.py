"""Byte simulator of a Keysight 33500-series generator (33511B), written from its SCPI guide.

Framing and ranges are :class:`Keysight33500Wire`'s (:mod:`sim_backends.keysight_setup`),
the SCPI grammar :mod:`sim_backends.scpi`'s. A program message ends with LF; several
commands may share it, separated by ``;``, a header without a leading colon continuing
the previous one's path (``FREQ:STAR 10;STOP 20``). Headers are case-insensitive, short
or long, with the manual's optional nodes; numbers take SI suffixes (``1 KHZ``,
``200 MV``, ``2 VPP``) and ``MIN``, ``MAX``, ``DEF``. The replies of one message's queries
are joined by ``;`` and end with one LF; numbers come as ``+1.00000000000000E+03``.

Errors go to the queue ``SYST:ERR?`` reads, oldest first, ``+0,"No error"`` when empty,
and set their bit of the standard event register (``*ESR?``); a full queue's last entry
becomes ``-350,"Queue overflow"``. An unknown header, or a missing query or setting
form, is -113; a value outside the ranges -222 and changes nothing [guess: the real one
may clip]; offset and amplitude beyond the output together -221.

The world models the sine only: FUNC, the pulse, ramp and square shape, the arbitrary
waveforms, PHAS and the trigger output are stored and reported, the world stays a sine
of its own phase. Amplitudes and offsets are what the instrument shows for its load
(``OUTP:LOAD``, default 50 ohm); the world's generator drives a high-impedance
amplifier, so it gets the open-circuit voltage, shown x (R + 50) / R. ``OUTP OFF`` (the
power-on state) puts the world's generator at its own minimum amplitude and zero offset.
``SWE:STAT ON`` sets the world's sweep from ``FREQ:STAR``, ``FREQ:STOP``, ``SWE:SPAC`` and
``SWE:TIME`` (rate = 1 / time); trigger source ``IMM`` repeats it back to back, ``BUS``
runs one per ``*TRG``. What the world cannot play (a burst, AM, FM or PM; a sweep with a
hold or return time, or on ``EXT`` or ``TIM`` triggers) is ``wire.unmodelled`` (-241
"Hardware missing", as a unit without the option) and changes nothing; switching any of
them off is taken.
"""

import math
import re
from collections.abc import Callable
from dataclasses import fields, replace

from labgyro.errors import InputError
from sim_backends import scpi
from sim_backends.keysight_setup import (
    BUILT_IN_ARBS,
    FIELDS,
    FUNCTIONS,
    Keysight33500Setup,
    Keysight33500Wire,
    numeric_ranges,
)
from sim_backends.scpi import ScpiError
from sim_backends.scpi_instrument import Query, Row, ScpiInstrument, Setter
from sim_backends.world import SweepKind, World

__all__ = ["Keysight33500Setup", "Keysight33500Simulator", "Keysight33500Wire", "ScpiError"]

#: The generator's output impedance, ohm.
SOURCE_OHM = 50.0
#: ``OUTP:LOAD`` range, ohm, besides INFinity [manual].
MIN_LOAD, MAX_LOAD = 1.0, 10e3
SINE_CREST = 2.0 * math.sqrt(2.0)
SWEEP_KINDS = {"LIN": SweepKind.LINEAR, "LOG": SweepKind.LOG}
#: What a pulse's width must fit: its period (the frequency) and the width or duty cycle.
PULSE_SHAPE = {"function", "frequency", "pulse_width", "pulse_duty"}
#: A volatile arbitrary waveform's name: a letter, then letters, digits, ``_`` [guess: 12].
_ARB_NAME = re.compile(r"[A-Za-z][A-Za-z0-9_]{0,11}")

#: Parameters that are functions of the set-up's fields (V, Hz, s).
DERIVED: dict[str, Callable[[Keysight33500Setup], float]] = {
    "centre": lambda s: (s.start + s.stop) / 2.0,
    "span": lambda s: s.stop - s.start,
    "high": lambda s: s.offset + s.amplitude_vpp / 2.0,
    "low": lambda s: s.offset - s.amplitude_vpp / 2.0,
    "pulse_period": lambda s: 1.0 / s.frequency,
    "pulse_edge": lambda s: s.pulse_lead,
}


def _changed(old: Keysight33500Setup, new: Keysight33500Setup) -> set[str]:
    """The names of the fields ``new`` changes."""
    return {f.name for f in fields(new) if getattr(new, f.name) != getattr(old, f.name)}


class Keysight33500Simulator(ScpiInstrument):
    """The 33500's SCPI command set on ``world.generator``; :meth:`feed` takes the wire bytes.

    The set-up is kept here, starting as ``wire.reset``; the world's generator is driven
    from the first command that changes what it outputs. ``errors``: the error queue;
    ``display_text``: ``DISP:TEXT``; ``volatile``: the downloaded waveforms (name: points).
    """

    def __init__(self, world: World, wire: Keysight33500Wire | None = None) -> None:
        self.wire = wire = wire or Keysight33500Wire()
        super().__init__(
            terminator=wire.terminator,
            reply_terminator=wire.reply_terminator,
            identity=wire.identity,
            options=wire.options,
            queue_length=wire.queue_length,
            suffixes=wire.suffixes,
            scpi_version=wire.scpi_version,
        )
        self.world = world
        self.setup = wire.reset
        self.display_text = ""
        self.volatile: dict[str, int] = {}
        self._saved: dict[int, Keysight33500Setup] = {}
        bare, ask = self.bare, self.bare_query
        self.add_commands(
            [
                ("[SOURce]:FREQuency:CENTer", self._set_centre, self._derived("centre")),
                ("[SOURce]:FREQuency:SPAN", self._set_span, self._derived("span")),
                ("[SOURce]:FUNCtion:PULSe:PERiod", self._set_period, self._derived("pulse_period")),
                (
                    "[SOURce]:FUNCtion:PULSe:TRANsition[:BOTH]",
                    self._set_edges,
                    self._number("pulse_lead"),
                ),
                (
                    "[SOURce]:FUNCtion:ARBitrary",
                    self._select_arb,
                    ask(lambda: scpi.quoted(self.setup.arb)),
                ),
                ("[SOURce]:DATA:ARBitrary", self._download(False), None),
                ("[SOURce]:DATA:ARBitrary:DAC", self._download(True), None),
                ("[SOURce]:DATA:VOLatile:CLEar", bare(self._clear_volatile), None),
                ("[SOURce]:DATA:VOLatile:CATalog", None, ask(self._catalogue)),
                (
                    "[SOURce]:VOLTage[:LEVel][:IMMediate][:AMPLitude]",
                    self._set_amplitude,
                    self._amplitude,
                ),
                (
                    "[SOURce]:VOLTage[:LEVel][:IMMediate]:HIGH",
                    self._level(True),
                    self._derived("high"),
                ),
                (
                    "[SOURce]:VOLTage[:LEVel][:IMMediate]:LOW",
                    self._level(False),
                    self._derived("low"),
                ),
                ("[SOURce]:PHASe:SYNChronize", bare(lambda: None), None),
                ("[SOURce]:APPLy", None, ask(self._applied)),
                *(
                    (
                        f"[SOURce]:APPLy:{short}{long[len(short) :].lower()}",
                        self._apply(short),
                        None,
                    )
                    for short, long in FUNCTIONS
                ),
                ("OUTPut:LOAD", self._set_load, ask(lambda: scpi.number_reply(self.setup.load))),
                ("SYSTem:BEEPer[:IMMediate]", bare(lambda: None), None),
                (
                    "DISPlay:TEXT[:DATA]",
                    self._set_display,
                    ask(lambda: scpi.quoted(self.display_text)),
                ),
                ("DISPlay:TEXT:CLEar", bare(self._clear_display), None),
                ("*TRG", bare(self._trigger), None),
                ("*RST", bare(self._reset), None),
                ("*SAV", self._save, None),
                ("*RCL", self._recall, None),
            ]
        )
        self.add_commands(self._field(header, name, kind) for header, name, kind in FIELDS)

    def _field(self, header: str, name: str, kind: object) -> Row:
        """The row of a plain parameter: a number, a flag or a choice."""
        if kind is None:
            return header, self._numeric(name), self._number(name)
        if kind is bool:
            setter = lambda argument: self._change(**{name: scpi.boolean(argument)})  # noqa: E731
            return (
                header,
                setter,
                self.bare_query(lambda: "1" if getattr(self.setup, name) else "0"),
            )
        choices = kind

        def set_choice(argument: str) -> None:
            self._change(**{name: scpi.choice(argument, choices)})

        return header, set_choice, self.bare_query(lambda: str(getattr(self.setup, name)))

    # -- settings -------------------------------------------------------------------------

    def _ranges(self) -> dict[str, tuple]:
        return numeric_ranges(self.wire, self.setup)

    def _value(self, name: str, argument: str) -> float:
        """A numeric parameter of ``name``: a number (in its units), MIN, MAX or DEF."""
        units, low, high = self._ranges()[name]
        if name == "burst_cycles" and argument.upper() in ("INF", "INFINITY"):
            return math.inf
        reset = self.wire.reset
        default = DERIVED[name](reset) if name in DERIVED else getattr(reset, name)
        value, _ = scpi.numeric(argument, units, minimum=low, maximum=high, default=default)
        return value

    def _numeric(self, name: str) -> Setter:
        return lambda argument: self._change(**{name: self._value(name, argument)})

    def _set_amplitude(self, argument: str) -> None:
        """``VOLT x [VPP|VRMS|DBM|V]``: in the suffix's unit, else in VOLT:UNIT (V: VPP or
        VRMS as set [guess], V pp under DBM); a sine's RMS or dBm into the load as V pp."""
        units, low, high = self._ranges()["amplitude_vpp"]
        setup = self.setup
        value, unit = scpi.numeric(
            argument, units, minimum=low, maximum=high, default=self.wire.reset.amplitude_vpp
        )
        if argument.strip().upper().startswith(("MIN", "MAX", "DEF")):
            self._change(amplitude_vpp=value)
            return
        if unit in ("", "V"):
            unit = setup.unit if not (unit == "V" and setup.unit == "DBM") else "VPP"
        self._change(amplitude_vpp=self._vpp(value, unit, setup.load))

    def _level(self, high: bool) -> Setter:
        """``VOLT:HIGH`` / ``VOLT:LOW``, V: the other level kept, amplitude and offset follow."""

        def set_level(argument: str) -> None:
            level = self._value("high" if high else "low", argument)
            setup = self.setup
            top, bottom = DERIVED["high"](setup), DERIVED["low"](setup)
            top, bottom = (level, bottom) if high else (top, level)
            if top <= bottom:
                raise ScpiError(scpi.SETTINGS_CONFLICT)
            self._change(amplitude_vpp=top - bottom, offset=(top + bottom) / 2.0)

        return set_level

    def _set_centre(self, argument: str) -> None:
        """``FREQ:CENT f``: the span kept, start and stop moved."""
        centre, setup = self._value("centre", argument), self.setup
        half = (setup.stop - setup.start) / 2.0
        self._change(start=centre - half, stop=centre + half)

    def _set_span(self, argument: str) -> None:
        """``FREQ:SPAN f`` (negative: downwards): the centre kept, start and stop moved."""
        span, setup = self._value("span", argument), self.setup
        centre = (setup.start + setup.stop) / 2.0
        self._change(start=centre - span / 2.0, stop=centre + span / 2.0)

    def _set_period(self, argument: str) -> None:
        """``FUNC:PULS:PER s``: the frequency is 1 / period (one parameter [manual])."""
        self._change(frequency=1.0 / self._value("pulse_period", argument))

    def _set_edges(self, argument: str) -> None:
        """``FUNC:PULS:TRAN[:BOTH] s``: both edges."""
        edge = self._value("pulse_edge", argument)
        self._change(pulse_lead=edge, pulse_trail=edge)

    def _set_load(self, argument: str) -> None:
        """``OUTP:LOAD ohms|INF|MIN|MAX``: the shown amplitude and offset follow, the output not."""
        if argument.upper() in ("INF", "INFINITY"):
            load = math.inf
        else:
            load, _ = scpi.numeric(argument, ("OHM",), minimum=MIN_LOAD, maximum=MAX_LOAD)
            if not MIN_LOAD <= load <= MAX_LOAD:
                raise ScpiError(scpi.DATA_OUT_OF_RANGE)
        setup = self.setup
        scale = self._emf_factor(setup.load) / self._emf_factor(load)
        unit = "VPP" if load == math.inf and setup.unit == "DBM" else setup.unit
        self._change(
            load=load,
            amplitude_vpp=setup.amplitude_vpp * scale,
            offset=setup.offset * scale,
            unit=unit,
        )

    def _apply(self, function: str) -> Setter:
        """``APPL:<function> [f [,amplitude [,offset]]]`` (each omitted or DEF: the power-on
        value [manual, recalled]; amplitude in VOLT:UNIT or its suffix): the waveform with
        the output on and sweep and burst off [manual]; a square's duty cycle 50 %, a ramp's
        symmetry 100 % [manual]; DC takes only the offset, noise no frequency [manual]."""

        def apply(argument: str) -> None:
            values = scpi.parameters(argument)
            if len(values) > 3:
                raise ScpiError(scpi.PARAMETER_NOT_ALLOWED)
            values += ["DEF"] * (3 - len(values))
            setup, ranges, reset = self.setup, self._ranges(), self.wire.reset
            frequency, _ = scpi.numeric(values[0], ranges["frequency"][0], default=reset.frequency)
            amplitude, unit = scpi.numeric(values[1], ranges["amplitude_vpp"][0], default=math.nan)
            offset, _ = scpi.numeric(values[2], ranges["offset"][0], default=reset.offset)
            if math.isnan(amplitude):
                amplitude_vpp = reset.amplitude_vpp
            else:
                unit = setup.unit if unit in ("", "V") else unit
                amplitude_vpp = self._vpp(amplitude, unit, setup.load)
            changes = {"frequency": frequency, "amplitude_vpp": amplitude_vpp, "offset": offset}
            if function == "DC":
                changes = {"offset": changes["offset"]}
            elif function == "NOIS":
                del changes["frequency"]
            extra = {"square_duty": 50.0} if function == "SQU" else {}
            extra |= {"ramp_symmetry": 100.0} if function == "RAMP" else {}
            self._change(
                function=function, output=True, sweep=False, burst=False, **changes, **extra
            )

        return apply

    def _select_arb(self, argument: str) -> None:
        """``FUNC:ARB name``: a downloaded waveform or a built-in one (-256 if neither [guess])."""
        name = self._name(argument)
        known = {*self.volatile, *BUILT_IN_ARBS}
        found = next((k for k in known if k.upper() == name.upper()), None)
        if found is None:
            raise ScpiError(scpi.FILE_NAME_NOT_FOUND)
        self._change(arb=found)

    def _download(self, dac: bool) -> Setter:
        """``DATA:ARB name, v, ...`` (-1 to 1) or ``DATA:ARB:DAC name, n, ...`` (+-32767) into
        volatile memory; a name already there is -221 [guess]."""

        def download(argument: str) -> None:
            name, *points = scpi.parameters(argument)
            name = self._name(name)
            if _ARB_NAME.fullmatch(name) is None:
                raise ScpiError(scpi.ILLEGAL_PARAMETER)
            if name in self.volatile:
                raise ScpiError(scpi.SETTINGS_CONFLICT)
            wire = self.wire
            if not wire.min_arb_points <= len(points) <= wire.max_arb_points:
                raise ScpiError(scpi.DATA_OUT_OF_RANGE)
            limit = 32767 if dac else 1.0
            for point in points:
                value, _ = scpi.numeric(point)
                if abs(value) > limit or (dac and not value.is_integer()):
                    raise ScpiError(scpi.DATA_OUT_OF_RANGE)
            self.volatile[name] = len(points)

        return download

    def _clear_volatile(self) -> None:
        """``DATA:VOL:CLE``: every download gone; a selected one falls back to the default."""
        self.volatile.clear()
        if self.setup.arb not in BUILT_IN_ARBS:
            self._change(arb=self.wire.reset.arb)

    def _set_display(self, argument: str) -> None:
        self.display_text = scpi.string(argument)

    def _clear_display(self) -> None:
        self.display_text = ""

    def _trigger(self) -> None:
        """``*TRG``: a single sweep runs (source BUS); any other source: -211 [manual]."""
        setup = self.setup
        if setup.trigger_source != "BUS":
            raise ScpiError(scpi.TRIGGER_IGNORED)
        if setup.sweep:
            self.world.generator.trigger()

    def _reset(self) -> None:
        """``*RST``: the power-on set-up; the status, saved states and downloads stay [SCPI]."""
        self._become(self.wire.reset)
        self.display_text = ""

    def _save(self, argument: str) -> None:
        states = self.wire.states
        self._saved[scpi.integer(argument, states.start, states.stop - 1)] = self.setup

    def _recall(self, argument: str) -> None:
        """``*RCL n``: a saved state; a location never saved is -256 [guess]."""
        states = self.wire.states
        location = scpi.integer(argument, states.start, states.stop - 1)
        if location not in self._saved:
            raise ScpiError(scpi.FILE_NAME_NOT_FOUND)
        self._become(self._saved[location])

    # -- the set-up and the world ---------------------------------------------------------

    def _change(self, **values: object) -> None:
        self._become(replace(self.setup, **values))

    def _become(self, new: Keysight33500Setup) -> None:
        """Check the changed values of ``new``, then drive the world's generator to it."""
        old = self.setup
        requested = _changed(old, new)
        if "unit" in requested and new.unit == "DBM" and new.load == math.inf:  # [manual]
            raise ScpiError(scpi.SETTINGS_CONFLICT)
        ranges = numeric_ranges(self.wire, new)
        for name in requested & ranges.keys():
            value, (_, low, high) = getattr(new, name), ranges[name]
            if name == "burst_cycles" and value == math.inf:
                continue
            if not (math.isfinite(value) and low <= value <= high):
                raise ScpiError(scpi.DATA_OUT_OF_RANGE)
        if requested & {"amplitude_vpp", "offset"}:
            peak = (abs(new.offset) + new.amplitude_vpp / 2.0) * self._emf_factor(new.load)
            if peak > 2.0 * self.wire.max_output:
                raise ScpiError(scpi.SETTINGS_CONFLICT)
        new = self._coupled(old, new)
        if new.function == "PULS" and _changed(old, new) & PULSE_SHAPE:
            narrowest = self.wire.min_pulse_width
            if not narrowest <= new.pulse_width <= 1.0 / new.frequency - narrowest:
                raise ScpiError(scpi.SETTINGS_CONFLICT)  # [manual]
        before, after = self._world_target(old), self._world_target(new)
        generator = self.world.generator
        try:
            if after[0] != before[0]:
                generator.set_frequency(after[0])
            if after[1] != before[1]:
                generator.set_amplitude(after[1])
            if after[2] != before[2]:
                generator.set_offset(after[2])
            if after[3] != before[3]:
                if after[3] is None:
                    generator.modulation_off()
                else:
                    kind, start, stop, rate, continuous = after[3]
                    generator.set_sweep(kind, start, stop, rate, continuous=continuous)
        except InputError:
            raise ScpiError(scpi.DATA_OUT_OF_RANGE) from None
        self.setup = new

    @staticmethod
    def _coupled(old: Keysight33500Setup, new: Keysight33500Setup) -> Keysight33500Setup:
        """``new`` with the pulse width and duty cycle, one parameter, made to agree: a new
        width or duty sets the other; a new frequency keeps the one FUNC:PULS:HOLD names."""
        if new.pulse_width != old.pulse_width:
            return replace(new, pulse_duty=100.0 * new.pulse_width * new.frequency)
        if new.pulse_duty != old.pulse_duty:
            return replace(new, pulse_width=new.pulse_duty / 100.0 / new.frequency)
        if new.frequency != old.frequency:
            if new.pulse_hold == "WIDT":
                return replace(new, pulse_duty=100.0 * new.pulse_width * new.frequency)
            return replace(new, pulse_width=new.pulse_duty / 100.0 / new.frequency)
        return new

    def _world_target(
        self, setup: Keysight33500Setup
    ) -> tuple[float, float, float, tuple[SweepKind, float, float, float, bool] | None]:
        """What the world's generator outputs for ``setup``: frequency, Vpp and offset at
        the amplifier's input, and the sweep (kind, start, stop, rate, repeating) or None;
        ``wire.unmodelled`` for what the world cannot play."""
        if setup.burst or setup.am or setup.fm or setup.pm:
            raise ScpiError(self.wire.unmodelled)
        if setup.output:
            emf = self._emf_factor(setup.load)
            amplitude, offset = setup.amplitude_vpp * emf, setup.offset * emf
        else:
            amplitude, offset = self.world.generator.limits.min_amplitude, 0.0
        sweep = None
        if setup.sweep:
            plain = not (setup.hold_time or setup.return_time)
            if setup.trigger_source not in ("IMM", "BUS") or not plain:
                raise ScpiError(self.wire.unmodelled)
            sweep = (
                SWEEP_KINDS[setup.spacing],
                setup.start,
                setup.stop,
                1.0 / setup.sweep_time,
                setup.trigger_source == "IMM",
            )
        return setup.frequency, amplitude, offset, sweep

    @staticmethod
    def _emf_factor(load: float) -> float:
        """Open-circuit voltage over the voltage shown for a load of ``load`` ohm."""
        return 1.0 if load == math.inf else (load + SOURCE_OHM) / load

    @staticmethod
    def _vpp(value: float, unit: str, load: float) -> float:
        """A sine's amplitude ``value`` in ``unit`` (VPP, VRMS, DBM into ``load``) as V pp."""
        if unit == "VPP":
            return value
        if unit == "VRMS":
            return value * SINE_CREST
        if load == math.inf:  # dBm needs a load [manual]
            raise ScpiError(scpi.SETTINGS_CONFLICT)
        try:
            return SINE_CREST * math.sqrt(1e-3 * load * 10.0 ** (value / 10.0))
        except OverflowError:
            return math.inf

    # -- queries --------------------------------------------------------------------------

    def _limits_or(self, name: str, argument: str, value: Callable[[], float]) -> str:
        """``value()``, or with MIN or MAX the limit of ``name``."""
        word = argument.upper()
        if not word:
            return scpi.number_reply(value())
        _, low, high = self._ranges()[name]
        if word in ("MIN", "MINIMUM", "MAX", "MAXIMUM"):
            return scpi.number_reply(low if word.startswith("MIN") else high)
        raise ScpiError(scpi.ILLEGAL_PARAMETER)

    def _number(self, name: str) -> Query:
        return lambda argument: self._limits_or(name, argument, lambda: getattr(self.setup, name))

    def _derived(self, name: str) -> Query:
        """A value computed from the set-up (:data:`DERIVED`)."""
        read = DERIVED[name]
        return lambda argument: self._limits_or(name, argument, lambda: read(self.setup))

    def _amplitude(self, argument: str) -> str:
        """``VOLT?`` in VOLT:UNIT."""
        if argument:
            return self._number("amplitude_vpp")(argument)
        setup = self.setup
        vpp = setup.amplitude_vpp
        if setup.unit == "VRMS":
            return scpi.number_reply(vpp / SINE_CREST)
        if setup.unit == "DBM":
            dbm = 10.0 * math.log10((vpp / SINE_CREST) ** 2 / setup.load / 1e-3)
            return scpi.number_reply(dbm)
        return scpi.number_reply(vpp)

    def _applied(self) -> str:
        """``APPL?``: ``"SIN +1.0E+03,+1.0E-01,+0.0E+00"`` (amplitude in VOLT:UNIT)."""
        setup = self.setup
        amplitude = self._amplitude("")
        numbers = [scpi.number_reply(setup.frequency), amplitude, scpi.number_reply(setup.offset)]
        return scpi.quoted(f"{setup.function} {','.join(numbers)}")

    def _catalogue(self) -> str:
        """``DATA:VOL:CAT?``: the downloaded waveforms' names, quoted, comma-separated."""
        return ",".join(scpi.quoted(name) for name in self.volatile) or scpi.quoted("")

    @staticmethod
    def _name(argument: str) -> str:
        """A waveform name, quoted or bare."""
        text = argument.strip()
        if not text:
            raise ScpiError(scpi.MISSING_PARAMETER)
        return scpi.string(text) if text[0] in "\"'" else text
