"""NI-DAQmx eddy-current acquisition against a fake of the part of nidaqmx it uses."""

import ctypes
import threading

import nidaqmx._lib
import nidaqmx.errors
import numpy as np
import pytest
from nidaqmx.constants import AcquisitionType, TerminalConfiguration
from nidaqmx.error_codes import DAQmxErrors

from drivers.interfaces import (
    DAQ,
    Channel,
    CommunicationError,
    DataLossError,
    InstrumentTimeout,
    InterlockError,
)
from drivers.ni_daq import NiChannel, NiDaq, NidaqmxApi, NiDaqSettings, eddy_current_channels

ANTINODE = Channel("antinode", "m", sensitivity=1000.0, offset=0.5)  # 1 V/mm
NODE = Channel("node", "m", sensitivity=2000.0, offset=-0.25)


def overflow() -> nidaqmx.errors.DaqReadError:
    return nidaqmx.errors.DaqReadError(
        "samples no longer available", DAQmxErrors.SAMPLES_NO_LONGER_AVAILABLE.value, 0
    )


class FakeReader:
    """Delivers volts = channel + 0.001 * sample index, or raises at the scripted reads.

    ``hold`` (when given) makes every read wait until it is set, as a device without clock.
    """

    def __init__(self, failures: dict[int, BaseException], hold: threading.Event | None) -> None:
        self.failures = failures
        self.hold = hold
        self.reads = 0
        self.sample = 0
        self.raised = threading.Event()
        self.timeouts: list[float] = []

    def read_many_sample(self, data, number_of_samples_per_channel, timeout) -> int:
        if self.hold is not None:
            self.hold.wait()
        self.timeouts.append(timeout)
        read, self.reads = self.reads, self.reads + 1
        if read in self.failures:
            self.raised.set()
            raise self.failures[read]
        n = number_of_samples_per_channel
        indices = self.sample + np.arange(n)
        data[:, :n] = np.arange(data.shape[0])[:, None] + 0.001 * indices
        self.sample += n
        return n


def settings(**overrides) -> NiDaqSettings:
    options = {
        "channels": eddy_current_channels(ANTINODE, NODE),
        "samples_per_block": 10,
        "buffer_samples": 100,
        "read_timeout": 0.5,
        "queue_blocks": 3,
    } | overrides
    return NiDaqSettings(**options)


def acquisition(fake_nidaqmx, failures=None, hold=None, fail_on_channel=None):
    """A fake nidaqmx whose reader has the given failures, and a function making a NiDaq on it."""
    task_failures = {"add_ai_voltage_chan": fail_on_channel} if fail_on_channel else {}
    fake = fake_nidaqmx(task_failures, FakeReader(failures or {}, hold))
    return fake, lambda **overrides: NiDaq(settings(**overrides), api=fake.api())


def test_the_driver_is_a_daq(fake_nidaqmx):
    assert isinstance(NiDaq(settings(), api=acquisition(fake_nidaqmx)[0].api()), DAQ)


def test_start_configures_a_continuous_differential_task_at_1_khz(fake_nidaqmx):
    fake, make = acquisition(fake_nidaqmx)
    daq = make(samples_per_block=100, buffer_samples=10_000)
    daq.start()
    daq.stop()
    (task,) = fake.tasks
    assert task.name == "labgyro-eddy-current"
    assert task.calls == [
        (
            "add_ai_voltage_chan",
            f"Dev1/ai{index}",
            {
                "name_to_assign_to_channel": name,
                "terminal_config": TerminalConfiguration.DIFF,
                "min_val": -10.0,
                "max_val": 10.0,
            },
        )
        for index, name in enumerate(["antinode", "node", "excitation"])
    ] + [
        (
            "cfg_samp_clk_timing",
            1000.0,
            {"sample_mode": AcquisitionType.CONTINUOUS, "samps_per_chan": 10_000},
        ),
        # DAQmx would otherwise take the larger of samps_per_chan and its rate's default
        ("in_stream.input_buf_size", 10_000, {}),
    ]
    assert task.started and task.stopped and task.closed
    assert fake.reader.timeouts[0] == pytest.approx(0.1 + 0.5)


def test_blocks_are_calibrated_and_follow_without_gaps(fake_nidaqmx):
    _, make = acquisition(fake_nidaqmx)
    daq = make()
    daq.start()
    blocks = [daq.read_block() for _ in range(8)]
    daq.stop()
    assert [block.start_index for block in blocks] == list(range(0, 80, 10))
    assert [block.t0 for block in blocks] == pytest.approx([i / 100 for i in range(8)])
    first = blocks[0]
    assert first.channels == ("antinode", "node", "excitation")
    assert first.units == ("m", "m", "V")
    assert first.rate == 1000.0 and first.data.shape == (10, 3)
    volts = np.concatenate([block.data for block in blocks]) * [1000.0, 2000.0, 1.0] + [
        0.5,
        -0.25,
        0.0,
    ]
    expected = np.arange(3)[None, :] + 0.001 * np.arange(80)[:, None]
    np.testing.assert_allclose(volts, expected, atol=1e-12)


def test_overflow_is_a_data_loss_error_naming_the_sample_and_the_remedy(fake_nidaqmx):
    _, make = acquisition(fake_nidaqmx, failures={2: overflow()})
    daq = make()
    daq.start()
    assert [daq.read_block().start_index for _ in range(2)] == [0, 10]
    with pytest.raises(DataLossError, match="overflowed") as caught:
        daq.read_block()
    assert "at sample 20" in caught.value.command and "buffer_samples" in caught.value.remedy
    with pytest.raises(DataLossError):
        daq.read_block()  # the acquisition stays failed
    daq.stop()  # the error was delivered; stopping does not raise it again


def test_an_unread_overflow_is_raised_by_stop(fake_nidaqmx):
    fake, make = acquisition(fake_nidaqmx, failures={0: overflow()})
    daq = make()
    daq.start()
    assert fake.reader.raised.wait(timeout=10)
    with pytest.raises(DataLossError):
        daq.stop()


def test_a_daqmx_read_timeout_is_an_instrument_timeout(fake_nidaqmx):
    timeout = nidaqmx.errors.DaqReadError("timeout", DAQmxErrors.SAMPLES_NOT_YET_AVAILABLE.value, 3)
    _, make = acquisition(fake_nidaqmx, failures={0: timeout})
    daq = make()
    daq.start()
    with pytest.raises(InstrumentTimeout, match="did not arrive in time"):
        daq.read_block()
    daq.stop()


def test_another_daqmx_error_is_a_communication_error_with_its_code(fake_nidaqmx):
    error = nidaqmx.errors.DaqError("Device was removed.", -88705)
    _, make = acquisition(fake_nidaqmx, failures={1: error})
    daq = make()
    daq.start()
    daq.read_block()
    with pytest.raises(CommunicationError, match="-88705: Device was removed"):
        daq.read_block()
    daq.stop()


def test_an_unexpected_failure_in_the_thread_reaches_the_reader(fake_nidaqmx):
    _, make = acquisition(fake_nidaqmx, failures={0: RuntimeError("bug in the reader")})
    daq = make()
    daq.start()
    with pytest.raises(RuntimeError, match="bug in the reader"):
        daq.read_block()
    daq.stop()


def test_no_block_in_time_is_an_instrument_timeout(fake_nidaqmx):
    hold = threading.Event()
    _, make = acquisition(fake_nidaqmx, hold=hold)
    daq = make()
    daq.start()
    with pytest.raises(InstrumentTimeout, match=r"no block within 0\.01 s"):
        daq.read_block(timeout=0.01)
    hold.set()
    daq.stop()


def test_a_bad_channel_is_reported_at_start_and_the_task_closed(fake_nidaqmx):
    error = nidaqmx.errors.DaqError("Physical channel does not exist.", -200170)
    fake, make = acquisition(fake_nidaqmx, fail_on_channel=error)
    daq = make()
    with pytest.raises(CommunicationError, match="Dev1/ai0") as caught:
        daq.start()
    assert "-200170" in str(caught.value) and "NI MAX" in caught.value.remedy
    assert fake.tasks[0].closed
    with pytest.raises(InterlockError, match="not acquiring"):
        daq.read_block()


def test_start_twice_and_read_before_start_are_refused(fake_nidaqmx):
    _, make = acquisition(fake_nidaqmx)
    daq = make()
    with pytest.raises(InterlockError, match="call start"):
        daq.read_block()
    daq.start()
    with pytest.raises(InterlockError, match="already acquiring"):
        daq.start()
    daq.stop()
    daq.stop()  # stopping a stopped DAQ does nothing
    with pytest.raises(InterlockError):
        daq.read_block()


def test_the_daq_can_start_again_after_stop(fake_nidaqmx):
    fake, make = acquisition(fake_nidaqmx)
    daq = make()
    daq.start()
    daq.read_block()
    daq.safe_state()
    daq.start()
    assert daq.read_block().start_index == 0
    daq.close()
    assert len(fake.tasks) == 2 and all(task.closed for task in fake.tasks)


def test_without_the_driver_the_error_says_so():
    def no_driver(name: str):
        raise nidaqmx.errors.DaqNotFoundError("Could not find an installation of NI-DAQmx.")

    daq = NiDaq(settings(), api=NidaqmxApi(task=no_driver))
    with pytest.raises(CommunicationError, match="NI-DAQmx driver is not available") as caught:
        daq.start()
    assert "install the NI-DAQmx driver" in caught.value.remedy


def test_the_real_library_without_its_c_driver_gives_the_clear_error(monkeypatch):
    """The real nidaqmx package, its driver hidden on every platform, not a fake task."""

    def not_found(name: str):
        raise OSError(f"{name}: cannot open shared object file")

    monkeypatch.setattr(nidaqmx._lib, "find_library", lambda name: None)
    monkeypatch.setattr(ctypes.cdll, "LoadLibrary", not_found)
    if hasattr(ctypes, "windll"):
        monkeypatch.setattr(ctypes.windll, "LoadLibrary", not_found)
    for cached in ("_windll", "_cdll", "_encoding"):
        monkeypatch.setattr(nidaqmx._lib.lib_importer, cached, None)
    daq = NiDaq(settings())  # the default api: the real nidaqmx.Task
    with pytest.raises(CommunicationError, match="NI-DAQmx driver is not available") as caught:
        daq.start()
    assert isinstance(caught.value.__cause__, nidaqmx.errors.DaqNotFoundError)
    assert not isinstance(caught.value.__cause__, nidaqmx.errors.DaqError)


@pytest.mark.parametrize(
    ("options", "match"),
    [
        ({"channels": ()}, "present and unique"),
        ({"channels": eddy_current_channels(ANTINODE, ANTINODE)}, "unique"),
        ({"rate": 0.0}, "sample rate"),
        ({"buffer_samples": 15}, "at least two blocks"),
        ({"read_timeout": 0.0}, "read_timeout"),
    ],
)
def test_settings_are_checked(options, match):
    with pytest.raises(ValueError, match=match):
        settings(**options)


def test_channel_settings_are_checked():
    with pytest.raises(ValueError, match="terminal 'DIFFERENTIAL'"):
        NiChannel(ANTINODE, "Dev1/ai0", terminal="DIFFERENTIAL")
    with pytest.raises(ValueError, match="is empty"):
        NiChannel(ANTINODE, "Dev1/ai0", min_voltage=1.0, max_voltage=-1.0)
    with pytest.raises(ValueError, match=r"sensitivity 0\.0"):
        Channel("probe", "m", sensitivity=0.0)


def test_eddy_current_channels_place_the_probes_and_the_reference():
    channels = eddy_current_channels(
        ANTINODE, NODE, device="Dev2", terminal="RSE", voltage_range=5.0
    )
    assert [(ni.physical_channel, ni.channel.name, ni.terminal) for ni in channels] == [
        ("Dev2/ai0", "antinode", "RSE"),
        ("Dev2/ai1", "node", "RSE"),
        ("Dev2/ai2", "excitation", "RSE"),
    ]
    assert {(ni.min_voltage, ni.max_voltage) for ni in channels} == {(-5.0, 5.0)}
