"""The KCF shaker and its PA5100 signal generator / power amplifier, behind the Shaker interface.

The PA5100 has no known remote interface [unknown]. Two ways to drive it:

- :class:`ManualShaker`: the operator sets mode and level on the front panel; the driver
  asks through a callback supplied by the CLI or GUI and records every confirmation.
- :class:`DaqShaker`: an NI-DAQmx analog-output channel feeds the amplifier input with
  band-limited white noise or a sine, level in volts, never beyond a hard output limit
  (the channel's range is set to it and every waveform is checked before it is written).

Levels: white noise is its RMS value, a sine its amplitude (peak), V.
"""

import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import nidaqmx.errors
import numpy as np
import numpy.typing as npt
from nidaqmx.constants import AcquisitionType

from drivers.interfaces import (
    InstrumentError,
    InterlockError,
    LimitError,
    SafeStateError,
    ShakerMode,
    ShakerState,
    reads,
    removes_energy,
)
from drivers.ni_daq import NidaqmxApi, create_task, stop_and_close, translate_daq_error

_SAFE_STATE_REMEDY = "switch off the KCF PA5100 output by hand now"


def _check_request(instrument: str, command: str, frequency: float, level: float) -> None:
    """Refuse a non-finite or negative level or frequency (V, Hz) before anything else."""
    for label, value, unit in (("level", level, "V"), ("frequency", frequency, "Hz")):
        if not (math.isfinite(value) and value >= 0.0):
            raise LimitError(
                instrument,
                command,
                f"refused: {label} {value!r} {unit} must be finite and >= 0",
                f"give a finite, non-negative {label}",
            )


def _safe_state_error(instrument: str, error: BaseException) -> SafeStateError:
    return SafeStateError(
        instrument,
        "off",
        f"the shaker could not be switched off ({error}); THE SHAKER MAY STILL BE RUNNING",
        _SAFE_STATE_REMEDY,
    )


# ---------------------------------------------------------------------------------------
# Manual


@dataclass(frozen=True)
class OperatorRequest:
    """What the operator is asked to set on the PA5100.

    Attributes:
        target: the mode, level (V) and frequency (Hz) asked for.
        instruction: the sentence to show the operator.
    """

    target: ShakerState
    instruction: str


@dataclass(frozen=True)
class Confirmation:
    """The operator's answer to a request, at clock time ``at`` (s)."""

    request: OperatorRequest
    confirmed: bool
    at: float


#: Shows a request to the operator and returns True once it is done, False if declined.
AskOperator = Callable[[OperatorRequest], bool]


class ManualShaker:
    """A front-panel PA5100: every change is a request the operator confirms.

    The state starts as off with ``since == 0`` (the start-up procedure keeps the PA5100
    off unless the shaker is used; nobody has confirmed it yet).
    """

    def __init__(
        self,
        ask: AskOperator,
        *,
        clock: Callable[[], float] = time.time,
        name: str = "KCF PA5100 (manual)",
    ) -> None:
        """``ask`` shows a request and returns the operator's answer; ``clock`` is in s."""
        self.name = name
        self.confirmations: list[Confirmation] = []
        self._ask = ask
        self._clock = clock
        self._state = ShakerState(ShakerMode.OFF)

    @removes_energy
    def off(self) -> None:
        """Ask the operator to switch the output off."""
        self._request(ShakerState(ShakerMode.OFF), "Switch the KCF PA5100 output off.")

    def white_noise(self, level: float) -> None:
        """Ask for white noise of RMS ``level``, V."""
        _check_request(self.name, "white noise", 0.0, level)
        self._request(
            ShakerState(ShakerMode.WHITE_NOISE, level),
            f"Set the KCF PA5100 to white noise at {level:g} V RMS and start it.",
        )

    def sine(self, frequency: float, level: float) -> None:
        """Ask for a sine of ``frequency`` Hz and amplitude ``level``, V."""
        _check_request(self.name, "sine", frequency, level)
        self._request(
            ShakerState(ShakerMode.SINE, level, frequency),
            f"Set the KCF PA5100 to a sine of {frequency:g} Hz at {level:g} V amplitude "
            "and start it.",
        )

    @reads
    def state(self) -> ShakerState:
        """The last confirmed state."""
        return self._state

    @removes_energy
    def safe_state(self) -> None:
        """Off, confirmed; SafeStateError if the operator declines or cannot be asked."""
        try:
            self.off()
        except Exception as error:
            raise _safe_state_error(self.name, error) from error

    @removes_energy
    def close(self) -> None:
        """Safe state."""
        self.safe_state()

    def _request(self, target: ShakerState, instruction: str) -> None:
        request = OperatorRequest(target, instruction)
        confirmed = bool(self._ask(request))
        at = self._clock()
        self.confirmations.append(Confirmation(request, confirmed, at))
        if not confirmed:
            raise InterlockError(
                self.name,
                target.mode.value,
                f"the operator did not confirm: {instruction!r}",
                "set the PA5100 as asked and confirm, or abort the protocol",
            )
        self._state = ShakerState(target.mode, target.level, target.frequency, since=at)


# ---------------------------------------------------------------------------------------
# Driven by a DAQ analog output


@dataclass(frozen=True)
class DaqShakerSettings:
    """Analog-output settings of the DAQ-driven shaker.

    Attributes:
        physical_channel: DAQmx output channel wired to the PA5100 input.
        output_limit: hard limit of the output voltage, V: the channel range is
            +-output_limit and no waveform beyond it is written.
        rate: output sample rate, Hz.
        buffer_duration: length of the waveform that the device repeats, s; a sine's
            frequency is rounded to a multiple of 1/buffer_duration.
        noise_band: (low, high) pass band of the white noise, Hz.
        seed: seed of the noise generator.
        task_name: DAQmx task name.
    """

    physical_channel: str = "Dev1/ao0"
    output_limit: float = 1.0
    rate: float = 1000.0
    buffer_duration: float = 10.0
    noise_band: tuple[float, float] = (0.5, 50.0)
    seed: int = 0
    task_name: str = "labgyro-shaker"

    def __post_init__(self) -> None:
        if not (math.isfinite(self.output_limit) and self.output_limit > 0.0):
            raise ValueError(f"output_limit {self.output_limit!r} V must be finite and > 0")
        if not (self.rate > 0.0 and self.rate * self.buffer_duration >= 2.0):
            raise ValueError(
                f"rate {self.rate!r} Hz and buffer_duration {self.buffer_duration!r} s must "
                "give a buffer of at least two samples"
            )
        low, high = self.noise_band
        if not 0.0 <= low < high <= self.rate / 2.0:
            raise ValueError(
                f"noise band {self.noise_band!r} Hz must satisfy 0 <= low < high <= rate/2"
            )

    @property
    def buffer_samples(self) -> int:
        """Samples in the repeated waveform."""
        return round(self.rate * self.buffer_duration)


def band_limited_noise(
    samples: int, rate: float, band: tuple[float, float], rms: float, rng: np.random.Generator
) -> npt.NDArray[np.float64]:
    """Gaussian white noise of RMS ``rms`` (V) keeping only frequencies in ``band`` (Hz).

    The result is periodic in ``samples``, so a device repeating it adds no jump.
    """
    spectrum = np.fft.rfft(rng.standard_normal(samples))
    frequencies = np.fft.rfftfreq(samples, d=1.0 / rate)
    spectrum[(frequencies < band[0]) | (frequencies > band[1])] = 0.0
    noise = np.fft.irfft(spectrum, n=samples)
    return noise * (rms / np.sqrt(np.mean(noise**2)))


class DaqShaker:
    """The PA5100 fed from a DAQmx analog output (white noise or sine, level V)."""

    def __init__(
        self,
        settings: DaqShakerSettings | None = None,
        *,
        api: NidaqmxApi | None = None,
        clock: Callable[[], float] = time.time,
        name: str = "KCF PA5100 (DAQ)",
    ) -> None:
        """Nothing touches the device before the first command; ``clock`` is in s."""
        self.settings = settings or DaqShakerSettings()
        self.name = name
        self._api = api or NidaqmxApi()
        self._clock = clock
        self._rng = np.random.default_rng(self.settings.seed)
        self._task: Any = None
        self._state = ShakerState(ShakerMode.OFF)

    def white_noise(self, level: float) -> None:
        """Band-limited white noise of RMS ``level``, V; refused if its peak passes the limit."""
        _check_request(self.name, "white noise", 0.0, level)
        settings = self.settings
        noise = band_limited_noise(
            settings.buffer_samples, settings.rate, settings.noise_band, level, self._rng
        )
        peak = float(np.max(np.abs(noise)))
        if peak > settings.output_limit:
            raise LimitError(
                self.name,
                "white noise",
                f"refused: noise of {level:g} V RMS peaks at {peak:.3g} V, beyond the output "
                f"limit {settings.output_limit:g} V",
                "lower the level (peaks reach about 4 times the RMS value) or raise "
                "output_limit within the PA5100's input rating",
            )
        self._generate(noise, ShakerState(ShakerMode.WHITE_NOISE, level))

    def sine(self, frequency: float, level: float) -> None:
        """A sine of amplitude ``level`` V at ``frequency`` Hz, rounded to 1/buffer_duration."""
        _check_request(self.name, "sine", frequency, level)
        settings = self.settings
        if level > settings.output_limit:
            raise LimitError(
                self.name,
                "sine",
                f"refused: amplitude {level:g} V is beyond the output limit "
                f"{settings.output_limit:g} V",
                "lower the level or raise output_limit within the PA5100's input rating",
            )
        samples = settings.buffer_samples
        cycles = round(frequency * samples / settings.rate)
        if not 1 <= cycles < samples / 2:
            lowest, nyquist = 1.0 / settings.buffer_duration, settings.rate / 2.0
            raise LimitError(
                self.name,
                "sine",
                f"refused: frequency {frequency:g} Hz is outside [{lowest:g}, {nyquist:g}) Hz",
                "choose a frequency in range, or change buffer_duration or rate",
            )
        waveform = level * np.sin(2.0 * np.pi * cycles * np.arange(samples) / samples)
        actual = cycles * settings.rate / samples
        self._generate(waveform, ShakerState(ShakerMode.SINE, level, actual))

    @removes_energy
    def off(self) -> None:
        """Stop the waveform and hold the output at 0 V."""
        self._release()
        task = self._new_task()
        try:
            task.write(0.0, auto_start=True)
        except nidaqmx.errors.DaqError as error:
            raise translate_daq_error(error, self.name, "write(0 V)") from error
        finally:
            task.close()
        self._state = ShakerState(ShakerMode.OFF, since=self._clock())

    @reads
    def state(self) -> ShakerState:
        """What is being generated."""
        return self._state

    @removes_energy
    def safe_state(self) -> None:
        """Off; SafeStateError if the output cannot be brought to 0 V."""
        try:
            self.off()
        except InstrumentError as error:
            raise _safe_state_error(self.name, error) from error

    @removes_energy
    def close(self) -> None:
        """Safe state (the output task is released)."""
        self.safe_state()

    @reads
    def check_output(self) -> None:
        """Open the output task and its channel, then close it unwritten (bring-up).

        Raises what opening raises (the device or channel missing); writes nothing.
        """
        self._new_task().close()

    def _new_task(self) -> Any:
        """A task with the output channel, its range the hard limit."""
        limit = self.settings.output_limit
        task = create_task(self._api, self.settings.task_name, self.name)
        try:
            task.ao_channels.add_ao_voltage_chan(
                self.settings.physical_channel, min_val=-limit, max_val=limit
            )
        except nidaqmx.errors.DaqError as error:
            task.close()
            raise translate_daq_error(error, self.name, "add_ao_voltage_chan") from error
        return task

    def _generate(self, waveform: npt.NDArray[np.float64], state: ShakerState) -> None:
        """Replace any running output by ``waveform`` (V), repeated continuously."""
        self._release()
        task = self._new_task()
        try:
            task.timing.cfg_samp_clk_timing(
                self.settings.rate,
                sample_mode=AcquisitionType.CONTINUOUS,
                samps_per_chan=waveform.size,
            )
            task.write(waveform, auto_start=False)
            task.start()
        except nidaqmx.errors.DaqError as error:
            task.close()
            raise translate_daq_error(error, self.name, f"{state.mode.value} output") from error
        self._task = task
        self._state = ShakerState(state.mode, state.level, state.frequency, since=self._clock())

    def _release(self) -> None:
        """Stop and close the running output task, if any."""
        task, self._task = self._task, None
        if task is not None:
            stop_and_close(task, self.name)
