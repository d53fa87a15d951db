"""The instrument seams of the rig: interfaces, the data they exchange, and their errors.

Everything here is instrument-neutral and SI: rad, rad/s, rad/s^2, Hz, s, V, m.
Instrument units appear only inside a driver, at the wire. Protocols, the GUI, the
replay and the simulators depend on these names and nothing else.

Every instrument has a safe state, reached by ``safe_state()``: the table stopped, the
generator at minimum amplitude with modulation off, the shaker off, the DAQ stopped.
The rig calls it on any exit from a protocol; a failure to reach it is a
:class:`SafeStateError`, the loudest error of the hierarchy.

Errors: one hierarchy rooted at :class:`InstrumentError`; every message names the
instrument, the command and what to do.

What a method does to the instrument is declared next to it: :func:`reads` (it changes
nothing on the instrument) or :func:`removes_energy` (it only takes energy out: stop, servo
off, modulation off, output off, amplitude to its floor). Everything else may move or
energise something, and the rig refuses it while STOP is latched: a method nobody declared
is gated (:func:`effect_of`).
"""

import enum
import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Protocol, TypeVar, runtime_checkable

import numpy as np
import numpy.typing as npt

# ---------------------------------------------------------------------------------------
# What a method does to its instrument


class Effect(enum.StrEnum):
    """What a driver method declares it does to the instrument (see the module docstring)."""

    READ = "read"
    REMOVES_ENERGY = "removes energy"


_Method = TypeVar("_Method", bound=Callable[..., Any])
#: The attribute a declaration sets on the function (functools.wraps carries it over).
EFFECT_ATTRIBUTE = "__instrument_effect__"


def _declare(effect: Effect) -> Callable[[_Method], _Method]:
    def declare(method: _Method) -> _Method:
        target = method.fget if isinstance(method, property) else method
        setattr(target, EFFECT_ATTRIBUTE, effect)
        return method

    return declare


#: Declares a method a read: it asks the instrument something and changes nothing on it.
reads = _declare(Effect.READ)
#: Declares a method energy-removing: it stops motion, switches a servo, a modulation or an
#: output off, or lowers an output to its floor, and nothing else.
removes_energy = _declare(Effect.REMOVES_ENERGY)


def effect_of(instrument: object, method: str) -> Effect | None:
    """What ``method`` of ``instrument`` (an object or a class) declares it does, or None.

    None is the default: the method may move or energise something.
    """
    kind = instrument if isinstance(instrument, type) else type(instrument)
    attribute = getattr(kind, method, None)
    if isinstance(attribute, property):
        attribute = attribute.fget
    found = getattr(attribute, EFFECT_ATTRIBUTE, None)
    return found if isinstance(found, Effect) else None


# ---------------------------------------------------------------------------------------
# Errors


class InstrumentError(Exception):
    """An instrument could not do what was asked; the message names instrument, command, remedy.

    Attributes:
        instrument: which instrument (model and port), e.g. ``"Aerosmith 1291BR (COM3)"``.
        command: the command concerned, as sent or as it would have been sent.
        problem: what went wrong.
        remedy: what the operator or programmer can do about it.
    """

    def __init__(self, instrument: str, command: str, problem: str, remedy: str) -> None:
        self.instrument = instrument
        self.command = command
        self.problem = problem
        self.remedy = remedy
        super().__init__(f"{instrument}, command {command!r}: {problem}. Remedy: {remedy}")


class CommunicationError(InstrumentError):
    """The link failed: the port could not be opened, written or read."""


class InstrumentTimeout(CommunicationError):
    """No (complete) reply arrived within the transport's timeout."""


class ProtocolError(InstrumentError):
    """A reply arrived but is not what the command set allows; ``raw`` holds its bytes."""

    def __init__(
        self, instrument: str, command: str, problem: str, remedy: str, raw: bytes
    ) -> None:
        self.raw = raw
        super().__init__(instrument, command, f"{problem} (reply bytes {raw!r})", remedy)


class CommandRejected(ProtocolError):
    """The instrument answered with an error: it did not accept or could not execute the command."""


class LimitError(InstrumentError):
    """A value is outside a configured limit; refused before anything was sent."""


class InterlockError(InstrumentError):
    """A precondition of safe operation does not hold (servo off, operator declined, ...)."""


class DataLossError(InstrumentError):
    """Samples were lost (a buffer overflowed): the record has a gap and acquisition stopped."""


class SafeStateError(InstrumentError):
    """The instrument could not be put in its safe state; act on the hardware at once."""


# ---------------------------------------------------------------------------------------
# Data types


@dataclass(frozen=True)
class TableStatus:
    """What a rate table reports about itself.

    Attributes:
        servo_on: the servo (software controller) is on.
        moving: the table is moving (its rate is above the driver's standstill threshold).
        position: angular position, rad.
        rate: angular rate, rad/s (signed).
        faults: the faults reported, as text; empty when none.
    """

    servo_on: bool
    moving: bool
    position: float
    rate: float
    faults: tuple[str, ...] = ()


class ShakerMode(enum.StrEnum):
    """What the shaker is doing."""

    OFF = "off"
    WHITE_NOISE = "white-noise"
    SINE = "sine"


@dataclass(frozen=True)
class ShakerState:
    """The shaker's mode and level.

    Attributes:
        mode: off, white noise or sine.
        level: white noise: RMS level, V; sine: amplitude (peak), V; 0 when off.
        frequency: sine frequency, Hz; 0 unless the mode is sine.
        since: time at which this state was reached (or confirmed by the operator), s
            since the epoch on the driver's clock.
    """

    mode: ShakerMode
    level: float = 0.0
    frequency: float = 0.0
    since: float = 0.0


#: Relative margin below the input range at which a voltage counts as clipped (the
#: round trip volts -> calibrated value -> volts is not exact in floating point).
CLIP_TOLERANCE = 1e-9


@dataclass(frozen=True)
class Channel:
    """One DAQ channel and its linear calibration from volts to the channel's unit.

    value = (voltage - offset) / sensitivity.

    Attributes:
        name: channel name, e.g. ``"antinode"``.
        unit: SI unit of the calibrated value, e.g. ``"m"`` or ``"V"``.
        sensitivity: volts per unit of the value, V/unit (V/m for a probe); not zero.
        offset: voltage read at a value of zero, V.
        input_range: the DAQ reads volts within +-input_range, V (> 0); a voltage at the
            limit has clipped. None when not known.
    """

    name: str
    unit: str
    sensitivity: float = 1.0
    offset: float = 0.0
    input_range: float | None = None

    def volts(self, values: npt.ArrayLike) -> npt.NDArray[np.float64]:
        """The voltages at the input of calibrated ``values``, V."""
        return np.asarray(values, dtype=float) * self.sensitivity + self.offset

    def at_input_range(self, values: npt.ArrayLike) -> npt.NDArray[np.bool_]:
        """Which calibrated ``values`` read a voltage at the input range (clipped)."""
        volts = self.volts(values)
        if self.input_range is None:
            return np.zeros(volts.shape, dtype=bool)
        return np.abs(volts) >= self.input_range * (1.0 - CLIP_TOLERANCE)

    def __post_init__(self) -> None:
        if not (math.isfinite(self.sensitivity) and self.sensitivity != 0.0):
            raise ValueError(
                f"channel {self.name!r}: sensitivity {self.sensitivity!r} V/{self.unit} "
                "must be finite and not zero"
            )
        if not math.isfinite(self.offset):
            raise ValueError(f"channel {self.name!r}: offset {self.offset!r} V must be finite")
        if self.input_range is not None and not (
            math.isfinite(self.input_range) and self.input_range > 0.0
        ):
            raise ValueError(
                f"channel {self.name!r}: input range {self.input_range!r} V must be finite and > 0"
            )


@dataclass(frozen=True, eq=False)
class Block:
    """A run of consecutive samples of every channel.

    Attributes:
        start_index: index of the first sample since the acquisition started; the next
            block of a gap-free stream starts at ``next_index``.
        rate: sample rate, Hz.
        channels: channel names, one per column.
        units: unit of each column.
        data: (samples x channels) float64 array of calibrated values.
    """

    start_index: int
    rate: float
    channels: tuple[str, ...]
    units: tuple[str, ...]
    data: npt.NDArray[np.float64]

    def __post_init__(self) -> None:
        if self.data.ndim != 2 or self.data.shape[1] != len(self.channels):
            raise ValueError(
                f"block data of shape {self.data.shape} does not have one column for each "
                f"of the {len(self.channels)} channels {self.channels}"
            )
        if len(self.units) != len(self.channels):
            raise ValueError(f"{len(self.units)} units given for {len(self.channels)} channels")
        if not (math.isfinite(self.rate) and self.rate > 0.0):
            raise ValueError(f"block sample rate {self.rate!r} Hz must be finite and > 0")

    @property
    def t0(self) -> float:
        """Time of the first sample since the acquisition started, s."""
        return self.start_index / self.rate

    @property
    def n_samples(self) -> int:
        """Number of samples per channel."""
        return self.data.shape[0]

    @property
    def next_index(self) -> int:
        """Index of the sample that follows this block."""
        return self.start_index + self.n_samples


# ---------------------------------------------------------------------------------------
# Interfaces


@runtime_checkable
class SafeInstrument(Protocol):
    """What every instrument offers the rig: a safe state, and release of the hardware.

    The interfaces declare what each of their methods does (:func:`reads`,
    :func:`removes_energy`, or neither: it may move or energise something); a driver
    declares the same next to its own methods, and may declare its extra methods.
    A DAQ's ``start`` and ``read_block`` are reads: acquiring moves and energises nothing.
    """

    @removes_energy
    def safe_state(self) -> None:
        """Put the instrument in its safe state; raise SafeStateError if that fails."""
        ...

    @removes_energy
    def close(self) -> None:
        """Reach the safe state, then release the port or task."""
        ...


@runtime_checkable
class RateTable(SafeInstrument, Protocol):
    """A single-axis rate table. Angles rad, rates rad/s (signed), accelerations rad/s^2.

    Safe state: stopped.
    """

    def servo_on(self) -> None:
        """Switch the servo (software controller) on."""
        ...

    @removes_energy
    def servo_off(self) -> None:
        """Stop the table, then switch the servo off."""
        ...

    def set_max_rate(self, rate: float) -> None:
        """Set the controller's maximum allowable rate, rad/s (> 0)."""
        ...

    def set_acceleration(self, acceleration: float) -> None:
        """Set the acceleration of position moves, rad/s^2 (> 0)."""
        ...

    def set_profile_velocity(self, rate: float) -> None:
        """Set the velocity of position moves, rad/s (> 0)."""
        ...

    def jog(self, rate: float) -> None:
        """Rotate at a constant signed rate, rad/s, until stopped."""
        ...

    def move_relative(self, angle: float) -> None:
        """Move by a signed angle from the current position, rad."""
        ...

    def move_absolute(self, angle: float) -> None:
        """Move to an angular position, rad."""
        ...

    @reads
    def position(self) -> float:
        """Angular position, rad."""
        ...

    @reads
    def rate(self) -> float:
        """Angular rate, rad/s (signed)."""
        ...

    @removes_energy
    def stop(self) -> None:
        """Stop any motion."""
        ...

    @reads
    def status(self) -> TableStatus:
        """Servo, motion, position, rate and faults."""
        ...


@runtime_checkable
class FunctionGenerator(SafeInstrument, Protocol):
    """A function generator. Frequencies Hz, amplitudes V peak-to-peak, offsets V.

    Safe state: modulation off, minimum amplitude, zero offset.
    """

    @reads
    def identify(self) -> str:
        """The instrument's identification string."""
        ...

    def sine(self, frequency: float, amplitude_vpp: float, offset: float = 0.0) -> None:
        """Output a sine of ``frequency`` Hz, ``amplitude_vpp`` V peak-to-peak, ``offset`` V."""
        ...

    def retune(self, frequency: float, amplitude_vpp: float) -> None:
        """Change a running sine's frequency (Hz) and amplitude (V peak-to-peak), nothing else.

        No waveform, modulation or offset command is sent, so the output carries on
        without a glitch (a resonance-tracking loop's update). Both values are checked
        before anything is sent.
        """
        ...

    def linear_sweep(
        self, start: float, stop: float, rate: float, *, continuous: bool = False
    ) -> float:
        """Sweep linearly from ``start`` to ``stop`` Hz, ``rate`` sweeps per second (Hz).

        ``continuous`` repeats the sweep; otherwise each :meth:`trigger` runs one sweep.
        Returns the sweep rate actually set, Hz (an instrument may round it).
        """
        ...

    def log_sweep(
        self, start: float, stop: float, rate: float, *, continuous: bool = False
    ) -> float:
        """Sweep logarithmically; arguments and result as for :meth:`linear_sweep`."""
        ...

    def trigger(self) -> None:
        """Start one single-trigger sweep."""
        ...

    @removes_energy
    def modulation_off(self) -> None:
        """Stop any sweep or modulation; the carrier stays on."""
        ...


@runtime_checkable
class Shaker(SafeInstrument, Protocol):
    """A shaker adding a fluctuation to the table rate. Levels V, frequencies Hz.

    Safe state: off.
    """

    @removes_energy
    def off(self) -> None:
        """Stop shaking."""
        ...

    def white_noise(self, level: float) -> None:
        """Shake with band-limited white noise of RMS ``level``, V."""
        ...

    def sine(self, frequency: float, level: float) -> None:
        """Shake with a sine of ``frequency`` Hz and amplitude (peak) ``level``, V."""
        ...

    @reads
    def state(self) -> ShakerState:
        """Mode, level and frequency now."""
        ...


@runtime_checkable
class DAQ(SafeInstrument, Protocol):
    """A continuous, gap-free acquisition of calibrated channels.

    Safe state: stopped (the DAQ only reads, so stopping is all there is to do).
    """

    @property
    def channels(self) -> tuple[Channel, ...]:
        """The channels, in column order of every Block."""
        ...

    @property
    def rate(self) -> float:
        """Sample rate, Hz."""
        ...

    @reads
    def start(self) -> None:
        """Start acquiring; the first block starts at sample index 0."""
        ...

    @reads
    def read_block(self, timeout: float | None = None) -> Block:
        """The next block; raises DataLossError on a gap, InstrumentTimeout after ``timeout`` s."""
        ...

    @removes_energy
    def stop(self) -> None:
        """Stop acquiring and release the hardware task."""
        ...


@dataclass(frozen=True)
class LinkEvent:
    """A transport's link went down or came back.

    Attributes:
        instrument: the transport's instrument name.
        state: ``"lost"`` (the port failed and was closed) or ``"reconnected"`` (it was
            opened again and the driver restored its settings).
        detail: what happened, in words.
        may_be_moving: on ``lost``, whether the instrument may still be moving (a rate
            table whose last motion was not stopped): the rig latches STOP.
    """

    instrument: str
    state: str
    detail: str
    may_be_moving: bool = False
