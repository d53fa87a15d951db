"""Driver of the Keysight (Agilent) 33500-series waveform generators (SCPI over LAN, USB, GPIB).

Commands and replies end with LF. After every setting the driver reads ``SYST:ERR?``;
a reply other than ``+0,"No error"`` is a :class:`CommandRejected` naming the command
and the error, after the rest of the queue is read out. Values are range checked before
anything is sent (a :class:`LimitError`); the ranges are settings. The safe state is
sweep off, zero offset and the minimum amplitude; the output relay is left as it is.
On :meth:`Keysight33500.open` the ``*IDN?`` reply must name a 33500-series model and
stale errors are read out of the queue (kept in ``stale_errors``), so they are not
blamed on the first setting.

Sources (searched through the project's ``search`` tool, 2026-12-23):

- Confirmed from the 33500 Series Operating and Service Guide (copies on easymanua.ls
  p. 62 and manualshive p. 216): ``VOLTage:UNIT {VPP|VRMS|DBM}``,
  ``OUTPut[1|2]:LOAD {<ohms>|INFinity|MIN|MAX}`` (1 ohm to 10 kohm or infinite, default
  50 ohm); a changed load setting changes the displayed amplitude and offset, not the
  output; 10 Vpp into 50 ohm, 20 Vpp into an open circuit; "Data out of range" and
  "Settings conflict" errors. Keysight-family SCPI manuals: ``SYSTem:ERRor?`` reads the
  queue first in first out, ``+0,"No error"`` when empty, entries like
  ``-113,"Undefined header"``.
- From other drivers of the series (PyMeasure ``agilent33500``, QCoDeS
  ``KeysightAgilent_33XXX``): the short forms ``FUNC SIN``, ``FREQ``, ``VOLT``,
  ``VOLT:OFFS``, ``OUTP``, ``OUTP:LOAD``, ``TRIG:SOUR IMM|EXT|TIM|BUS``, ``*TRG``; the
  frequency range 1 uHz to 20 MHz (33511B/33512B; 30 MHz for 33521B/33522B); the model
  field of ``*IDN?`` (``33522B``).
- From the 33500B data sheet, as the brief states it: the minimum amplitude 1 mVpp into
  50 ohm.
- [guess] ``SWE:STAT``, ``FREQ:STAR``, ``FREQ:STOP``, ``SWE:SPAC LIN|LOG``,
  ``SWE:TIME`` as standard SCPI sweep forms (not found in a 33500 page); the
  ``SWE:TIME`` range 1 ms to 250 000 s (from memory of the guide, not confirmed); that
  ``TRIG:SOUR IMM`` repeats the sweep back to back and ``BUS`` runs one per ``*TRG``.
"""

import math
import re
from dataclasses import dataclass, field
from typing import Any, Self

from drivers.interfaces import (
    CommandRejected,
    InstrumentError,
    ProtocolError,
    reads,
    removes_energy,
)
from drivers.replies import malformed, reply_text
from drivers.transport import LineSettings, SerialInstrument

MODEL = "Keysight 33500"

#: Output impedance of the generator, ohm: a load setting R means EMF = V (R + 50) / R.
SOURCE_OHM = 50.0
#: Longest error queue the driver reads out at once (the queue's length is [unknown]).
MAX_QUEUED_ERRORS = 32
#: ``SYST:ERR?`` reply: signed code, comma, quoted text.
_ERROR_REPLY = re.compile(r'([+-]?\d{1,6}),"(.*)"', re.DOTALL)


@dataclass(frozen=True)
class Keysight33500Settings:
    """Wire settings and ranges of a 33500-series generator.

    Attributes:
        line: LF after a command, replies end with LF [manual: SCPI message terminator].
        expected_model: a substring the model field of ``*IDN?`` must contain.
        load: the ``OUTP:LOAD`` setting, ``"INF"`` (the amplifier's high-impedance
            input) or ``50`` (ohm). Amplitudes and offsets are what the instrument shows
            for that load.
        min_frequency, max_frequency: sine frequency range, Hz (1 uHz to 20 MHz, the
            33511B/33512B; the 33521B/33522B reach 30 MHz).
        min_amplitude_vpp, max_amplitude_vpp: amplitude range into 50 ohm, V pp (1 mVpp
            [data sheet] to 10 Vpp [manual]); doubled with load ``"INF"``.
        max_output: largest |offset| + amplitude / 2 into 50 ohm, V (5 V [manual, from
            10 Vpp]); doubled with load ``"INF"``.
        min_sweep_time, max_sweep_time: ``SWE:TIME`` range, s [guess: 1 ms to 250 000 s].
        rig_section: the rig file's table these settings come from, named by errors.
    """

    line: LineSettings = field(
        default_factory=lambda: LineSettings(write_terminator=b"\n", read_terminators=(b"\n",))
    )
    expected_model: str = "335"
    load: str | int = "INF"
    min_frequency: float = 1e-6
    max_frequency: float = 20e6
    min_amplitude_vpp: float = 0.001
    max_amplitude_vpp: float = 10.0
    max_output: float = 5.0
    min_sweep_time: float = 1e-3
    max_sweep_time: float = 250e3
    rig_section: str = "generator"

    def __post_init__(self) -> None:
        if self.load not in ("INF", 50):
            raise ValueError(f"33500 load {self.load!r} must be 'INF' or 50 (ohm)")

    @property
    def load_factor(self) -> float:
        """How much larger the shown values are at this load than into 50 ohm: 2 or 1."""
        return 2.0 if self.load == "INF" else 1.0

    @property
    def amplitude_range(self) -> tuple[float, float]:
        """Smallest and largest amplitude at the configured load, V pp."""
        factor = self.load_factor
        return self.min_amplitude_vpp * factor, self.max_amplitude_vpp * factor

    @property
    def output_limit(self) -> float:
        """Largest |offset| + amplitude / 2 at the configured load, V."""
        return self.max_output * self.load_factor


def number(value: float) -> str:
    """``value`` as an SCPI decimal number: up to 10 significant digits, never ``-0``."""
    text = f"{value + 0.0:.10g}"
    return "0" if text == "-0" else text


class Keysight33500(SerialInstrument):
    """A 33500-series generator behind the FunctionGenerator interface (Hz, V pp, V).

    Construct it on an open port, or with :meth:`open` on a URL (``socket://host:5025``,
    a VISA resource, ...), which checks the identity first.
    """

    MODEL = MODEL
    Settings = Keysight33500Settings
    settings: Keysight33500Settings

    #: The frequency last set, Hz (restored after a lost link).
    _frequency_sent: float | None = None
    #: The offset last set, V (what :meth:`retune` checks the peak output with).
    _offset_sent: float = 0.0
    #: Whether this driver has set ``VOLT:UNIT VPP`` on the port it has open.
    _unit_is_vpp: bool = False
    #: The errors queued before :meth:`open` (or a reconnect) read them out: (code, text).
    stale_errors: tuple[tuple[int, str], ...] = ()

    @classmethod
    def open(cls, url: str, settings: Any = None, **kwargs: Any) -> Self:
        """Open ``url``, check ``*IDN?``, read out stale errors; on failure the port is closed."""
        generator = super().open(url, settings, **kwargs)
        try:
            generator.identify()
            generator.stale_errors = tuple(generator.read_errors())
        except InstrumentError:
            generator.transport.close()
            raise
        return generator

    # -- common commands -----------------------------------------------------------------

    @reads
    def identify(self) -> str:
        """``*IDN?``: the identification, checked to name a model with ``expected_model``."""
        raw = self.transport.query("*IDN?")
        return parse_identity(raw, self.transport.instrument, self.settings.expected_model)

    @reads
    def read_errors(self) -> list[tuple[int, str]]:
        """``SYST:ERR?`` until ``+0``: every queued error (code, text), oldest first."""
        errors: list[tuple[int, str]] = []
        with self.transport.lock:
            for _ in range(MAX_QUEUED_ERRORS + 1):
                raw = self.transport.query("SYST:ERR?")
                code, text = parse_error(raw, self.transport.instrument)
                if code == 0:
                    return errors
                errors.append((code, text))
        raise ProtocolError(
            self.transport.instrument,
            "SYST:ERR?",
            f"the error queue did not empty after {MAX_QUEUED_ERRORS} reads",
            "check that the instrument on the port is a 33500; switch it off and on",
            raw,
        )

    # -- output --------------------------------------------------------------------------

    def sine(self, frequency: float, amplitude_vpp: float, offset: float = 0.0) -> None:
        """A sine: sweep off, ``frequency`` Hz, ``amplitude_vpp`` V pp, ``offset`` V, output on.

        Every value is checked before the first byte; the offset is zeroed before the
        amplitude changes, so no intermediate state exceeds the output range.
        """
        self._check_frequency(f"FREQ {number(frequency)}", frequency)
        self._check_amplitude(f"VOLT {number(amplitude_vpp)}", amplitude_vpp)
        self._check_offset(f"VOLT:OFFS {number(offset)}", offset)
        self._check_peak(f"VOLT:OFFS {number(offset)}", offset, amplitude_vpp)
        with self.transport.lock:
            self.modulation_off()
            self._set("FUNC SIN")
            self._set(f"OUTP:LOAD {self.settings.load}")
            self._set("VOLT:UNIT VPP")
            self._unit_is_vpp = True
            self.set_frequency(frequency)
            self.set_offset(0.0)
            self.set_amplitude(amplitude_vpp)
            if offset != 0.0:
                self.set_offset(offset)
            self.output_on()

    def retune(self, frequency: float, amplitude_vpp: float) -> None:
        """A running sine's new frequency and amplitude: ``FREQ``, then ``VOLT`` only.

        A resonance-tracking loop's update: no function, sweep, load, offset or output
        command, so the output carries on. ``VOLT:UNIT VPP`` goes first only when this
        driver has not set it since it opened the port (it changes no voltage). Both
        values, and the peak output with the offset last set, are checked first.
        """
        tune, level = f"FREQ {number(frequency)}", f"VOLT {number(amplitude_vpp)}"
        self._check_frequency(tune, frequency)
        self._check_amplitude(level, amplitude_vpp)
        self._check_peak(level, self._offset_sent, amplitude_vpp)
        with self.transport.lock:
            if not self._unit_is_vpp:
                self._set("VOLT:UNIT VPP")
                self._unit_is_vpp = True
            self.set_frequency(frequency)
            self._set(level)

    def set_frequency(self, frequency: float) -> None:
        """``FREQ``: output frequency, Hz."""
        command = f"FREQ {number(frequency)}"
        self._check_frequency(command, frequency)
        self._set(command)
        self._frequency_sent = frequency

    def set_amplitude(self, amplitude_vpp: float) -> None:
        """``VOLT``: amplitude, V pp (in the unit last set; :meth:`sine` sets ``VPP``)."""
        command = f"VOLT {number(amplitude_vpp)}"
        self._check_amplitude(command, amplitude_vpp)
        self._set(command)

    def set_offset(self, offset: float) -> None:
        """``VOLT:OFFS``: DC offset, V."""
        command = f"VOLT:OFFS {number(offset)}"
        self._check_offset(command, offset)
        self._set(command)
        self._offset_sent = offset

    def output_on(self) -> None:
        """``OUTP ON``: close the output relay."""
        self._set("OUTP ON")

    @removes_energy
    def output_off(self) -> None:
        """``OUTP OFF``: open the output relay."""
        self._set("OUTP OFF")

    # -- sweeps ----------------------------------------------------------------------------

    def linear_sweep(
        self, start: float, stop: float, rate: float, *, continuous: bool = False
    ) -> float:
        """Linear sweep ``start`` to ``stop`` Hz, ``rate`` sweeps/s; returns the rate set, Hz.

        The sweep time sent is 1/``rate`` to 10 digits. ``continuous``: trigger source
        immediate (sweeps back to back); otherwise bus, and each :meth:`trigger` runs one.
        """
        return self._sweep("LIN", start, stop, rate, continuous)

    def log_sweep(
        self, start: float, stop: float, rate: float, *, continuous: bool = False
    ) -> float:
        """Logarithmic sweep; arguments and result as for :meth:`linear_sweep`."""
        return self._sweep("LOG", start, stop, rate, continuous)

    def trigger(self) -> None:
        """``*TRG``: run one sweep (trigger source bus)."""
        self._set("*TRG")

    @removes_energy
    def modulation_off(self) -> None:
        """``SWE:STAT OFF``: the sweep off; the carrier stays on."""
        self._set("SWE:STAT OFF")

    # -- safety --------------------------------------------------------------------------

    @removes_energy
    def safe_state(self) -> None:
        """The load, minimum amplitude, zero offset, sweep, burst and modulation off, relay open.

        Our driver only ever sets a sweep; another program or the front panel may have
        left a burst, AM, FM or PM on, so the safe state ends every one the 33500 has.

        Every one is sent even when an earlier one fails: a lost or garbled reply does
        not mean the setting did not act, and the minimum amplitude matters most. The
        load setting changes no voltage, only what the amplitude's number means.
        """
        minimum = self.settings.amplitude_range[0]
        self.every_setting_or_unsafe(
            tuple(
                (command, lambda command=command: self._set(command))
                for command in (
                    f"OUTP:LOAD {self.settings.load}",
                    f"VOLT {number(minimum)}",
                    "VOLT:OFFS 0",
                    "SWE:STAT OFF",
                    "BURS:STAT OFF",
                    "AM:STAT OFF",
                    "FM:STAT OFF",
                    "PM:STAT OFF",
                    "OUTP OFF",
                )
            ),
            "the generator could not be set to minimum output with its output relay open",
            "THE EXCITATION MAY STILL BE ON",
            "press the 33500's Output key to switch the output off, or switch off the "
            f"amplifier; if it refuses the minimum, set [{self.settings.rig_section}] "
            f"min_amplitude (now {self.settings.min_amplitude_vpp:g} V into 50 ohm) in the "
            "rig file to what it takes",
        )
        self._offset_sent = 0.0

    @removes_energy
    def restore_safety(self) -> None:
        """On a reopened port: ``*IDN?``, stale errors read, then the safe state."""
        self.identify()
        self.stale_errors = tuple(self.read_errors())
        self._unit_is_vpp = False  # the instrument may have been switched off and on
        self.safe_state()

    def restore_settings(self) -> None:
        """After :meth:`restore_safety`: the sine waveform at the last frequency (output off)."""
        with self.transport.lock:
            self._set("FUNC SIN")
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

    def _sweep(
        self, spacing: str, start: float, stop: float, rate: float, continuous: bool
    ) -> float:
        starting, stopping = f"FREQ:STAR {number(start)}", f"FREQ:STOP {number(stop)}"
        self._check_frequency(starting, start)
        self._check_frequency(stopping, stop)
        if start == stop:
            raise self.refusal(stopping, f"sweep stop {stop!r} Hz", "different from the start")
        seconds = 1.0 / rate if math.isfinite(rate) and rate > 0.0 else math.nan
        timing = f"SWE:TIME {number(seconds)}"
        low, high = self.settings.min_sweep_time, self.settings.max_sweep_time
        if not low <= seconds <= high:
            raise self.refusal(
                timing, f"sweep rate {rate!r} Hz", f"in [{1 / high:g}, {1 / low:g}] Hz"
            )
        with self.transport.lock:
            for command in (
                "FUNC SIN",
                starting,
                stopping,
                f"SWE:SPAC {spacing}",
                timing,
                f"TRIG:SOUR {'IMM' if continuous else 'BUS'}",
                "SWE:STAT ON",
            ):
                self._set(command)
        return 1.0 / float(number(seconds))

    def _set(self, command: str) -> None:
        """Write a setting, then ``SYST:ERR?``; CommandRejected on an error, the queue read out."""
        with self.transport.lock:
            self.transport.write(command)
            raw = self.transport.query("SYST:ERR?")
            code, text = parse_error(raw, self.transport.instrument)
            if code == 0:
                return
            more = self.read_errors()
        listed = "; ".join(f'{c:+d},"{t}"' for c, t in [(code, text), *more])
        raise CommandRejected(
            self.transport.instrument,
            command,
            f"SYST:ERR? reports {listed} after the setting",
            "check the value against the 33500's ranges for the current function, load "
            f"and sweep (the load setting is [{self.settings.rig_section}] load)",
            raw,
        )

    def _check_frequency(self, command: str, frequency: float) -> None:
        low, high = self.settings.min_frequency, self.settings.max_frequency
        self.refuse_out_of_range(command, "frequency", frequency, low, high, "Hz")

    def _check_amplitude(self, command: str, vpp: float) -> None:
        low, high = self.settings.amplitude_range
        self.refuse_out_of_range(
            command, "amplitude", vpp, low, high, "V pp", f"at load {self.settings.load}"
        )

    def _check_offset(self, command: str, offset: float) -> None:
        limit = self.settings.output_limit
        if not abs(offset) <= limit:
            allowed = f"within +-{limit:g} V at load {self.settings.load}"
            raise self.refusal(command, f"offset {offset!r} V", allowed)

    def _check_peak(self, command: str, offset: float, vpp: float) -> None:
        limit = self.settings.output_limit
        if not abs(offset) + vpp / 2.0 <= limit:
            raise self.refusal(
                command,
                f"peak output |{offset!r}| + {vpp!r}/2 V",
                f"within {limit:g} V at load {self.settings.load}",
            )


def parse_error(raw: bytes, instrument: str) -> tuple[int, str]:
    """The ``SYST:ERR?`` reply ``<code>,"<text>"`` as (code, text)."""
    text = reply_text(raw, instrument, "SYST:ERR?")
    match = _ERROR_REPLY.fullmatch(text)
    if match is None:
        raise malformed(instrument, "SYST:ERR?", raw, 'an error entry such as +0,"No error"')
    return int(match.group(1)), match.group(2)


def parse_identity(raw: bytes, instrument: str, expected_model: str) -> str:
    """The ``*IDN?`` reply ``maker,model,serial,version``; the model contains ``expected_model``."""
    text = reply_text(raw, instrument, "*IDN?")
    fields = text.split(",")
    if len(fields) != 4 or expected_model not in fields[1]:
        raise ProtocolError(
            instrument,
            "*IDN?",
            f"the identification is not 'maker,<model with {expected_model}>,serial,version'",
            "connect the 33500-series generator, or set expected_model ([generator] in the "
            "rig file) to part of the model it names",
            raw,
        )
    return text
