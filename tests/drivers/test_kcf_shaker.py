"""KCF shaker: the operator-confirmed manual shaker and the DAQ-driven shaker (fake nidaqmx)."""

import math

import nidaqmx.errors
import numpy as np
import pytest
from nidaqmx.constants import AcquisitionType

from drivers.interfaces import (
    CommunicationError,
    InterlockError,
    LimitError,
    SafeStateError,
    Shaker,
    ShakerMode,
    ShakerState,
)
from drivers.kcf_shaker import (
    DaqShaker,
    DaqShakerSettings,
    ManualShaker,
    OperatorRequest,
    band_limited_noise,
)
from drivers.ni_daq import NidaqmxApi

# -- manual ------------------------------------------------------------------------------


class Operator:
    """Answers requests with the scripted answers and keeps what was asked."""

    def __init__(self, *answers: bool | BaseException) -> None:
        self.answers = list(answers)
        self.asked: list[OperatorRequest] = []

    def __call__(self, request: OperatorRequest) -> bool:
        self.asked.append(request)
        answer = self.answers.pop(0)
        if isinstance(answer, BaseException):
            raise answer
        return answer


def test_both_shakers_are_shakers(fake_nidaqmx):
    assert isinstance(ManualShaker(Operator()), Shaker)
    assert isinstance(DaqShaker(api=fake_nidaqmx().api()), Shaker)


def test_manual_shaker_asks_the_operator_and_records_the_confirmation(clock):
    operator = Operator(True, True, True)
    shaker = ManualShaker(operator, clock=clock)
    assert shaker.state() == ShakerState(ShakerMode.OFF)
    shaker.white_noise(0.5)
    assert shaker.state() == ShakerState(ShakerMode.WHITE_NOISE, 0.5, since=100.0)
    shaker.sine(2.0, 0.25)
    assert shaker.state() == ShakerState(ShakerMode.SINE, 0.25, 2.0, since=101.0)
    shaker.off()
    assert shaker.state() == ShakerState(ShakerMode.OFF, since=102.0)
    assert [request.instruction for request in operator.asked] == [
        "Set the KCF PA5100 to white noise at 0.5 V RMS and start it.",
        "Set the KCF PA5100 to a sine of 2 Hz at 0.25 V amplitude and start it.",
        "Switch the KCF PA5100 output off.",
    ]
    assert [(c.confirmed, c.at) for c in shaker.confirmations] == [
        (True, 100.0),
        (True, 101.0),
        (True, 102.0),
    ]
    assert shaker.confirmations[1].request.target == ShakerState(ShakerMode.SINE, 0.25, 2.0)


def test_a_declined_request_is_an_interlock_error_and_keeps_the_state(clock):
    shaker = ManualShaker(Operator(False), clock=clock)
    with pytest.raises(InterlockError, match="operator did not confirm"):
        shaker.white_noise(0.5)
    assert shaker.state().mode is ShakerMode.OFF
    assert [(c.confirmed, c.at) for c in shaker.confirmations] == [(False, 100.0)]


@pytest.mark.parametrize("answer", [False, RuntimeError("dialog closed")])
def test_a_safe_state_the_operator_does_not_confirm_is_reported_loudly(answer):
    shaker = ManualShaker(Operator(answer))
    with pytest.raises(SafeStateError, match="SHAKER MAY STILL BE RUNNING") as caught:
        shaker.close()
    assert "by hand" in caught.value.remedy


@pytest.mark.parametrize(
    ("call", "match"),
    [
        (lambda s: s.white_noise(-0.1), "level -0.1 V"),
        (lambda s: s.white_noise(math.nan), "level nan V"),
        (lambda s: s.sine(math.inf, 0.1), "frequency inf Hz"),
    ],
)
def test_manual_requests_with_bad_values_are_refused_unasked(call, match):
    operator = Operator()
    with pytest.raises(LimitError, match=match):
        call(ManualShaker(operator))
    assert operator.asked == []


# -- DAQ-driven --------------------------------------------------------------------------


def daq_shaker(fake, clock=None, **settings) -> DaqShaker:
    options = {"clock": clock} if clock else {}
    return DaqShaker(DaqShakerSettings(**settings), api=fake.api(), **options)


def test_white_noise_is_band_limited_at_the_rms_level_on_a_limited_channel(fake_nidaqmx, clock):
    fake = fake_nidaqmx()
    shaker = daq_shaker(fake, clock, output_limit=2.0, noise_band=(1.0, 20.0))
    shaker.white_noise(0.2)
    (task,) = fake.tasks
    assert task.calls[:2] == [
        ("add_ao_voltage_chan", "Dev1/ao0", {"min_val": -2.0, "max_val": 2.0}),
        (
            "cfg_samp_clk_timing",
            1000.0,
            {"sample_mode": AcquisitionType.CONTINUOUS, "samps_per_chan": 10_000},
        ),
    ]
    assert task.calls[2] == ("write", None, {"auto_start": False}) and task.started
    noise = task.written
    assert np.sqrt(np.mean(noise**2)) == pytest.approx(0.2)
    assert np.max(np.abs(noise)) <= 2.0
    power = np.abs(np.fft.rfft(noise)) ** 2
    frequencies = np.fft.rfftfreq(noise.size, d=1e-3)
    outside = (frequencies < 1.0) | (frequencies > 20.0)
    assert power[outside].sum() <= 1e-20 * power.sum()
    assert shaker.state() == ShakerState(ShakerMode.WHITE_NOISE, 0.2, since=100.0)


def test_noise_is_reproducible_for_a_seed():
    first, second, other = (
        band_limited_noise(1000, 1000.0, (1.0, 50.0), 1.0, np.random.default_rng(seed))
        for seed in (7, 7, 8)
    )
    np.testing.assert_array_equal(first, second)
    assert not np.array_equal(first, other)


def test_noise_whose_peaks_pass_the_hard_limit_is_refused_before_any_task(fake_nidaqmx):
    fake = fake_nidaqmx()
    with pytest.raises(LimitError, match="beyond the output limit 1 V"):
        daq_shaker(fake, output_limit=1.0).white_noise(0.5)
    assert fake.tasks == []


def test_sine_is_a_whole_number_of_periods_at_the_rounded_frequency(fake_nidaqmx):
    fake = fake_nidaqmx()
    shaker = daq_shaker(fake)
    shaker.sine(5.04, 0.5)
    waveform = fake.tasks[0].written
    assert waveform.size == 10_000
    assert np.max(np.abs(waveform)) == pytest.approx(0.5, rel=1e-6)
    expected = 0.5 * np.sin(2 * np.pi * 5.0 * np.arange(10_000) / 1000.0)
    np.testing.assert_allclose(waveform, expected, atol=1e-12)
    assert shaker.state().frequency == 5.0


@pytest.mark.parametrize(
    ("frequency", "level", "match"),
    [
        (5.0, 1.5, "amplitude 1.5 V is beyond the output limit 1 V"),
        (0.01, 0.5, "frequency 0.01 Hz is outside"),
        (500.0, 0.5, "frequency 500 Hz is outside"),
        (5.0, -0.5, "level -0.5 V"),
    ],
)
def test_sines_out_of_range_are_refused_before_any_task(fake_nidaqmx, frequency, level, match):
    fake = fake_nidaqmx()
    with pytest.raises(LimitError, match=match):
        daq_shaker(fake).sine(frequency, level)
    assert fake.tasks == []


def test_a_new_waveform_replaces_the_running_one(fake_nidaqmx):
    fake = fake_nidaqmx()
    shaker = daq_shaker(fake)
    shaker.sine(5.0, 0.5)
    shaker.sine(2.0, 0.25)
    first, second = fake.tasks
    assert first.stopped and first.closed
    assert second.started and not second.closed


def test_off_stops_the_waveform_and_holds_zero_volts(fake_nidaqmx, clock):
    fake = fake_nidaqmx()
    shaker = daq_shaker(fake, clock)
    shaker.sine(5.0, 0.5)
    shaker.off()
    running, zero = fake.tasks
    assert running.stopped and running.closed
    assert zero.calls == [
        ("add_ao_voltage_chan", "Dev1/ao0", {"min_val": -1.0, "max_val": 1.0}),
        ("write", None, {"auto_start": True}),
    ]
    assert zero.written == 0.0 and zero.closed
    assert shaker.state() == ShakerState(ShakerMode.OFF, since=101.0)


def test_a_failed_off_is_reported_loudly(fake_nidaqmx):
    fake = fake_nidaqmx({"write": nidaqmx.errors.DaqError("Device was removed.", -88705)})
    with pytest.raises(SafeStateError, match="SHAKER MAY STILL BE RUNNING"):
        daq_shaker(fake).close()
    assert fake.tasks[0].closed


def test_a_failed_write_closes_the_task_and_names_the_daqmx_error(fake_nidaqmx):
    fake = fake_nidaqmx({"write": nidaqmx.errors.DaqError("Output buffer underflow.", -200290)})
    with pytest.raises(CommunicationError, match="-200290"):
        daq_shaker(fake).sine(5.0, 0.5)
    assert fake.tasks[0].closed


def test_without_the_driver_the_daq_shaker_says_so():
    def no_driver(name: str):
        raise nidaqmx.errors.DaqNotFoundError("Could not find an installation of NI-DAQmx.")

    shaker = DaqShaker(api=NidaqmxApi(task=no_driver))
    with pytest.raises(CommunicationError, match="NI-DAQmx driver is not available"):
        shaker.sine(5.0, 0.5)


@pytest.mark.parametrize(
    ("options", "match"),
    [
        ({"output_limit": 0.0}, "output_limit"),
        ({"rate": 1.0, "buffer_duration": 1.0}, "at least two samples"),
        ({"noise_band": (10.0, 5.0)}, "noise band"),
        ({"noise_band": (1.0, 600.0)}, "noise band"),
    ],
)
def test_daq_shaker_settings_are_checked(options, match):
    with pytest.raises(ValueError, match=match):
        DaqShakerSettings(**options)
