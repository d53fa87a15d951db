"""Driver of the Stanford Research Systems DS345 function generator (RS-232).

Commands end with LF; replies end with CR or LF [drivers]. After every setting the
driver reads ``*ESR?`` and raises :class:`CommandRejected` when a query, execution or
command error bit is set, so a refused setting never passes silently. Values are range
checked before anything is sent; the ranges are settings ([unknown] in INSTRUMENTS.md).
The output cannot be switched off by command: the safe state is modulation off, zero
offset and the minimum amplitude (0 V where ``zero_output_allowed``). After a lost link
the reopened port gets ``*IDN?``, then the sine at the last frequency at that minimum.
"""

import enum
import math
from dataclasses import dataclass, field

from drivers.interfaces import (
    CommandRejected,
    ProtocolError,
    reads,
    removes_energy,
)
from drivers.replies import malformed, parse_float, parse_int, reply_text
from drivers.transport import LineSettings, SerialInstrument, format_fixed

MODEL = "SRS DS345"

#: Peak-to-peak over RMS voltage of a sine.
SINE_CREST = 2.0 * math.sqrt(2.0)
#: Load resistance the dBm unit refers to, ohm.
LOAD_OHM = 50.0


class Waveform(enum.IntEnum):
    """FUNC arguments."""

    SINE = 0
    SQUARE = 1
    TRIANGLE = 2
    RAMP = 3
    NOISE = 4
    ARBITRARY = 5


class SweepWaveform(enum.IntEnum):
    """MDWF arguments a sweep uses: one sweep per trigger, or a repeating ramp."""

    SINGLE = 0
    RAMP = 1


class AmplitudeUnit(enum.StrEnum):
    """AMPL unit suffixes: volts peak-to-peak, volts RMS, dBm into 50 ohm."""

    VPP = "VP"
    VRMS = "VR"
    DBM = "DB"


@dataclass(frozen=True)
class DS345Settings:
    """Wire settings and ranges; defaults follow INSTRUMENTS.md.

    Attributes:
        line: 9600 baud, 8 data bits, no parity, 2 stop bits, LF after a command,
            replies end with CR or LF [manual, via drivers].
        argument_separator: between command and argument (``FREQ 10``).
        decimals: decimals sent for frequencies (Hz), amplitudes, offsets (V), phases (deg).
        esr_error_bits: ``*ESR?`` bits that make a setting fail: 2 query error [manual],
            4 execution error and 5 command error [drivers, by analogy with the DS360].
        expected_model: the second field of the ``*IDN?`` reply.
        min_frequency, max_frequency: output frequency range, Hz: 1 uHz to 30.2 MHz, the
            DS345's sine range (INSTRUMENTS.md: "about 30 MHz" [drivers]), the same as the
            simulator's (sim_backends.config.DS345Wire).
        min_amplitude_vpp, max_amplitude_vpp: amplitude range, V peak-to-peak [unknown].
        max_output: largest |offset| + amplitude/2, V [unknown].
        min_sweep_rate, max_sweep_rate: RATE range, Hz [drivers: 0.001 Hz to 10 kHz].
        zero_output_allowed: the safe state sends ``AMPL 0VP`` instead of the minimum
            amplitude (two drivers do; whether the DS345 takes it is [unknown]).
        rig_section: the rig file's table these settings come from, named by errors.
    """

    line: LineSettings = field(
        default_factory=lambda: LineSettings(
            baudrate=9600, stopbits=2, write_terminator=b"\n", read_terminators=(b"\r", b"\n")
        )
    )
    argument_separator: str = " "
    decimals: int = 6
    esr_error_bits: int = 1 << 2 | 1 << 4 | 1 << 5
    expected_model: str = "DS345"
    min_frequency: float = 1e-6
    max_frequency: float = 30.2e6
    min_amplitude_vpp: float = 0.01
    max_amplitude_vpp: float = 10.0
    max_output: float = 5.0
    min_sweep_rate: float = 0.001
    max_sweep_rate: float = 10e3
    zero_output_allowed: bool = False
    rig_section: str = "generator"

    @property
    def off_amplitude_vpp(self) -> float:
        """The amplitude of the safe state, V pp: 0 where allowed, else the minimum."""
        return 0.0 if self.zero_output_allowed else self.min_amplitude_vpp


def vpp_of(value: float, unit: AmplitudeUnit) -> float:
    """A sine's amplitude given in ``unit`` as volts peak-to-peak (dBm into 50 ohm)."""
    if unit is AmplitudeUnit.VPP:
        return value
    vrms = (
        value if unit is AmplitudeUnit.VRMS else math.sqrt(1e-3 * 10.0 ** (value / 10.0) * LOAD_OHM)
    )
    return vrms * SINE_CREST


class DS345(SerialInstrument):
    """The DS345 behind the FunctionGenerator interface (Hz, V peak-to-peak, V).

    Construct it on an open port, or with :meth:`open` on a URL.
    """

    MODEL = MODEL
    Settings = DS345Settings
    settings: DS345Settings

    #: The frequency last set, Hz (restored after a lost link).
    _frequency_sent: float | None = None
    #: The offset last set, V (what :meth:`retune` checks the peak output with).
    _offset_sent: float = 0.0

    # -- common commands -----------------------------------------------------------------

    @reads
    def identify(self) -> str:
        """``*IDN?``: the identification, checked to name the configured model."""
        raw = self.transport.query("*IDN?")
        return parse_identity(raw, self.transport.instrument, self.settings.expected_model)

    def reset(self) -> None:
        """``*RST``: the instrument's default settings."""
        self._set("*RST")

    def clear_status(self) -> None:
        """``*CLS``: clear the status registers."""
        self._set("*CLS")

    @reads
    def event_status(self) -> int:
        """``*ESR?``: the standard event status register (reading clears it)."""
        return parse_esr(self.transport.query("*ESR?"), self.transport.instrument)

    # -- output --------------------------------------------------------------------------

    def sine(self, frequency: float, amplitude_vpp: float, offset: float = 0.0) -> None:
        """A plain sine: modulation off, ``frequency`` Hz, ``amplitude_vpp`` V pp, ``offset`` V.

        Every value is checked before the first byte; the offset is zeroed before the
        amplitude changes, so no intermediate state exceeds the output range.
        """
        self._check_frequency(self._spell("FREQ", frequency), frequency)
        self._check_amplitude(self._spell("AMPL", amplitude_vpp) + "VP", amplitude_vpp)
        self._check_offset(self._spell("OFFS", offset), offset)
        self._check_peak(self._spell("OFFS", offset), offset, amplitude_vpp)
        with self.transport.lock:
            self.modulation_off()
            self.set_function(Waveform.SINE)
            self.set_frequency(frequency)
            self.set_offset(0.0)
            self.set_amplitude(amplitude_vpp)
            if offset != 0.0:
                self.set_offset(offset)

    def retune(self, frequency: float, amplitude_vpp: float) -> None:
        """A running sine's new frequency and amplitude: ``FREQ``, then ``AMPL`` in V pp only.

        A resonance-tracking loop's update: no waveform, modulation or offset command is
        sent, so the output carries on (whether the DS345 changes frequency phase-
        continuously is [unknown]; its simulator does). Both values, and the peak output
        with the offset last set, are checked before the first byte.
        """
        tune = self._spell("FREQ", frequency)
        level = self._spell("AMPL", amplitude_vpp) + AmplitudeUnit.VPP.value
        self._check_frequency(tune, frequency)
        self._check_amplitude(level, amplitude_vpp)
        self._check_peak(level, self._offset_sent, amplitude_vpp)
        with self.transport.lock:
            self.set_frequency(frequency)
            self._set(level)

    def set_function(self, waveform: Waveform) -> None:
        """FUNC: the waveform."""
        self._set(f"FUNC{self.settings.argument_separator}{Waveform(waveform).value}")

    def set_frequency(self, frequency: float) -> None:
        """FREQ: output frequency, Hz."""
        command = self._spell("FREQ", frequency)
        self._check_frequency(command, frequency)
        self._set(command)
        self._frequency_sent = frequency

    def set_amplitude(self, amplitude_vpp: float) -> None:
        """AMPL: amplitude, V peak-to-peak (``AMPL xVP``)."""
        self.set_amplitude_in(amplitude_vpp, AmplitudeUnit.VPP)

    def set_amplitude_in(self, value: float, unit: AmplitudeUnit) -> None:
        """AMPL: amplitude in ``unit`` (V pp, V RMS, dBm); the range is checked as a sine's."""
        command = self._spell("AMPL", value) + AmplitudeUnit(unit).value
        self._check_amplitude(command, vpp_of(value, unit) if math.isfinite(value) else math.nan)
        self._set(command)

    @removes_energy
    def set_off_amplitude(self) -> None:
        """AMPL at the safe state's amplitude (:attr:`DS345Settings.off_amplitude_vpp`)."""
        command = self._spell("AMPL", self.settings.off_amplitude_vpp) + AmplitudeUnit.VPP.value
        self._set(command)

    def set_offset(self, offset: float) -> None:
        """OFFS: DC offset, V, |offset| <= max_output."""
        command = self._spell("OFFS", offset)
        self._check_offset(command, offset)
        self._set(command)
        self._offset_sent = offset

    def set_phase(self, phase: float) -> None:
        """PHSE: phase, rad, sent in deg reduced to [0, 360)."""
        command = self._spell("PHSE", math.degrees(phase) % 360.0)
        if not math.isfinite(phase):
            raise self.refusal(command, f"phase {phase!r} rad", "finite")
        self._set(command)

    @reads
    def frequency(self) -> float:
        """``FREQ?``: output frequency, Hz."""
        raw = self.transport.query("FREQ?")
        text = reply_text(raw, self.transport.instrument, "FREQ?")
        return parse_float(text, raw, self.transport.instrument, "FREQ?", "a frequency in Hz")

    @reads
    def amplitude(self) -> tuple[float, AmplitudeUnit]:
        """``AMPL?``: amplitude and the unit the instrument gives it in."""
        return parse_amplitude(self.transport.query("AMPL?"), self.transport.instrument)

    @reads
    def offset(self) -> float:
        """``OFFS?``: DC offset, V."""
        raw = self.transport.query("OFFS?")
        text = reply_text(raw, self.transport.instrument, "OFFS?")
        return parse_float(text, raw, self.transport.instrument, "OFFS?", "an offset in V")

    # -- sweeps and modulation -----------------------------------------------------------

    def linear_sweep(
        self, start: float, stop: float, rate: float, *, continuous: bool = False
    ) -> float:
        """Linear sweep of the sine ``start`` to ``stop`` Hz at ``rate`` Hz; returns the rate set.

        The rate is rounded to 2 significant digits. ``continuous``: a ramp repeating at
        ``rate`` (MDWF 1, internal trigger); otherwise a single sweep (MDWF 0, trigger
        source single) that each :meth:`trigger` runs once.
        """
        return self._sweep(0, start, stop, rate, continuous)

    def log_sweep(
        self, start: float, stop: float, rate: float, *, continuous: bool = False
    ) -> float:
        """Logarithmic sweep; arguments and result as for :meth:`linear_sweep`."""
        return self._sweep(1, start, stop, rate, continuous)

    def trigger(self) -> None:
        """``*TRG``: run one sweep (trigger source single)."""
        self._set("*TRG")

    @removes_energy
    def modulation_off(self) -> None:
        """MENA 0: sweep and modulation off."""
        self._set(f"MENA{self.settings.argument_separator}0")

    # -- safety --------------------------------------------------------------------------

    @removes_energy
    def safe_state(self) -> None:
        """Modulation off, zero offset, minimum amplitude; SafeStateError if that fails.

        Every one of the three is sent even when an earlier one fails: a lost or garbled
        reply does not mean the setting did not act, and the minimum amplitude matters most.
        """
        sep = self.settings.argument_separator
        self.every_setting_or_unsafe(
            (
                (f"MENA{sep}0", self.modulation_off),
                (f"OFFS{sep}0", lambda: self.set_offset(0.0)),
                (f"AMPL{sep}minimum", self.set_off_amplitude),
            ),
            "the generator could not be set to minimum output",
            "THE EXCITATION MAY STILL BE ON",
            "turn the DS345 amplitude down or switch off the Crown amplifier by hand; "
            f"if the DS345 refuses the minimum amplitude, set [{self.settings.rig_section}] "
            f"min_amplitude (now {self.settings.min_amplitude_vpp:g} V) or "
            f"zero_output_allowed (now {str(self.settings.zero_output_allowed).lower()}) "
            "in the rig file to what it takes",
        )

    @removes_energy
    def restore_safety(self) -> None:
        """On a reopened port: ``*IDN?``, then the output to its minimum (the safe state)."""
        self.identify()
        self.safe_state()

    def restore_settings(self) -> None:
        """After :meth:`restore_safety`: the sine at the last frequency (at the minimum amplitude).

        Nothing here raises the output: the waveform and the frequency only.
        """
        with self.transport.lock:
            self.set_function(Waveform.SINE)
            if self._frequency_sent is not None:
                self.set_frequency(self._frequency_sent)

    @removes_energy
    def close(self) -> None:
        """Safe state, then close the port (closed even when the safe state fails)."""
        try:
            self.safe_state()
        finally:
            self.transport.close()

    # -- internals -----------------------------------------------------------------------

    def _sweep(self, kind: int, start: float, stop: float, rate: float, continuous: bool) -> float:
        sep = self.settings.argument_separator
        for label, value in (("STFR", start), ("SPFR", stop)):
            self._check_frequency(self._spell(label, value), value)
        if start == stop:
            raise self.refusal(
                self._spell("SPFR", stop), f"sweep stop {stop!r} Hz", "different from the start"
            )
        rounded = float(f"{rate:.2g}") if math.isfinite(rate) else rate
        command = self._spell("RATE", rounded)
        low, high = self.settings.min_sweep_rate, self.settings.max_sweep_rate
        if not low <= rounded <= high:
            raise self.refusal(command, f"sweep rate {rate!r} Hz", f"in [{low:g}, {high:g}] Hz")
        waveform = SweepWaveform.RAMP if continuous else SweepWaveform.SINGLE
        with self.transport.lock:
            for setting in (
                f"FUNC{sep}{Waveform.SINE.value}",
                f"TSRC{sep}{1 if continuous else 0}",
                self._spell("STFR", start),
                self._spell("SPFR", stop),
                command,
                f"MTYP{sep}{kind}",
                f"MDWF{sep}{waveform.value}",
                f"MENA{sep}1",
            ):
                self._set(setting)
        return rounded

    def _spell(self, mnemonic: str, value: float) -> str:
        number = format_fixed(value, self.settings.decimals)
        return f"{mnemonic}{self.settings.argument_separator}{number}"

    def _set(self, command: str) -> None:
        """Write a setting, then read ``*ESR?``; raise CommandRejected on an error bit."""
        with self.transport.lock:
            self.transport.write(command)
            raw = self.transport.query("*ESR?")
        status = parse_esr(raw, self.transport.instrument)
        if status & self.settings.esr_error_bits:
            remedy = "check the value against the DS345's ranges for the current waveform and "
            remedy += "modulation"
            if command.startswith(("AMPL", "OFFS")):  # the ranges are the rig file's guesses
                section = self.settings.rig_section
                remedy += (
                    f"; if the instrument's output range differs, set [{section}] max_output "
                    f"(now {self.settings.max_output:g} V) and min_amplitude (now "
                    f"{self.settings.min_amplitude_vpp:g} Vpp) in the rig file"
                )
            raise CommandRejected(
                self.transport.instrument,
                command,
                f"*ESR? reports {describe_esr(status)} after the setting",
                remedy,
                raw,
            )

    def _check_frequency(self, command: str, frequency: float) -> None:
        low, high = self.settings.min_frequency, self.settings.max_frequency
        self.refuse_out_of_range(command, "frequency", frequency, low, high, "Hz")

    def _check_amplitude(self, command: str, vpp: float) -> None:
        low, high = self.settings.min_amplitude_vpp, self.settings.max_amplitude_vpp
        self.refuse_out_of_range(command, "amplitude", vpp, low, high, "V pp")

    def _check_offset(self, command: str, offset: float) -> None:
        limit = self.settings.max_output
        if not abs(offset) <= limit:
            raise self.refusal(command, f"offset {offset!r} V", f"within +-{limit:g} V")

    def _check_peak(self, command: str, offset: float, vpp: float) -> None:
        limit = self.settings.max_output
        if not abs(offset) + vpp / 2.0 <= limit:
            raise self.refusal(
                command, f"peak output |{offset!r}| + {vpp!r}/2 V", f"within {limit:g} V"
            )


_ESR_BITS = ((2, "a query error"), (4, "an execution error"), (5, "a command error"))


def describe_esr(status: int) -> str:
    """The error bits of an ``*ESR?`` value, in words."""
    named = [text for bit, text in _ESR_BITS if status >> bit & 1]
    return f"{' and '.join(named) or 'no error'} (ESR {status})"


def parse_esr(raw: bytes, instrument: str) -> int:
    """The ``*ESR?`` reply as an integer 0-255."""
    text = reply_text(raw, instrument, "*ESR?")
    return parse_int(text, raw, instrument, "*ESR?", "an event status byte", 0, 255)


_AMPLITUDE_UNITS = {unit.value: unit for unit in AmplitudeUnit}


def parse_amplitude(raw: bytes, instrument: str) -> tuple[float, AmplitudeUnit]:
    """The ``AMPL?`` reply, a number and a unit suffix (``1.234VP``)."""
    text = reply_text(raw, instrument, "AMPL?")
    unit = _AMPLITUDE_UNITS.get(text[-2:])
    if unit is None:
        raise malformed(instrument, "AMPL?", raw, "a number followed by VP, VR or DB")
    value = parse_float(text[:-2], raw, instrument, "AMPL?", "an amplitude")
    return value, unit


def parse_identity(raw: bytes, instrument: str, expected_model: str) -> str:
    """The ``*IDN?`` reply ``maker,model,serial,version``, checked to name ``expected_model``."""
    text = reply_text(raw, instrument, "*IDN?")
    fields = text.split(",")
    if len(fields) != 4 or fields[1].strip() != expected_model:
        raise ProtocolError(
            instrument,
            "*IDN?",
            f"the identification is not 'maker,{expected_model},serial,version'",
            "connect the DS345, or set expected_model ([generator] in the rig file) to the "
            "model the generator names",
            raw,
        )
    return text
