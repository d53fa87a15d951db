"""The simulated NI-DAQmx driver under the real nidaqmx-python, in process.

The truth is NI's documentation (the default buffer table, the state model's implicit
start, the status codes), nidaqmx-python's own classes (their return shapes and
defaults: the library runs unchanged on the simulated driver), and a second World of the
same seed for the samples the card must deliver.
"""

import json
import multiprocessing
import os
import threading
import time

import nidaqmx
import nidaqmx.errors
import numpy as np
import pytest
from nidaqmx._base_interpreter import BaseInterpreter
from nidaqmx.constants import READ_ALL_AVAILABLE, AcquisitionType
from nidaqmx.stream_readers import AnalogMultiChannelReader

from sim_backends.daqmx import client, wire
from sim_backends.daqmx.interpreter import SimulatedInterpreter
from sim_backends.daqmx.server import DriverServer
from sim_backends.nidaqmx_sim import SimulatedNidaqmx
from sim_backends.serve import WorldRunner
from sim_backends.world import World

WIRING = {"Dev1/ai0": "antinode", "Dev1/ai1": "node", "Dev1/ai2": "excitation"}


def card(world: World | None = None, **options) -> SimulatedNidaqmx:
    return SimulatedNidaqmx(world or World(), WIRING, **options)


def test_every_c_function_is_either_modelled_or_refused_saying_so():
    interpreter = SimulatedInterpreter(card().device)  # an abstract method would refuse this
    functions = [
        name
        for name in sorted(BaseInterpreter.__abstractmethods__)
        if not isinstance(getattr(BaseInterpreter, name), property)
    ]
    refused = [
        n for n in functions if getattr(SimulatedInterpreter, n).__dict__.get("modelled") is False
    ]
    for name in refused:
        arity = getattr(BaseInterpreter, name).__code__.co_argcount - 1
        with pytest.raises(nidaqmx.errors.DaqError) as raised:
            getattr(interpreter, name)(*[None] * arity)
        assert raised.value.error_code == -209876
        assert f"DAQmx function {name}" in str(raised.value) and "not modelled" in str(raised.value)
    modelled = set(functions) - set(refused)
    assert {"create_ai_voltage_chan", "read_analog_f64", "write_analog_f64"} <= modelled
    assert {"cfg_dig_edge_start_trig", "create_ai_thrmcpl_chan"} <= set(refused)


def test_a_range_of_physical_channels_is_named_as_daqmx_names_it():
    task = card().task()
    task.ai_channels.add_ai_voltage_chan("Dev1/ai0:2", "probe")
    task.ai_channels.add_ai_voltage_chan("Dev1/_ao0_vs_aognd")
    assert task.channel_names == ["probe0", "probe1", "probe2", "Dev1/_ao0_vs_aognd"]
    assert task.ai_channels["probe1"].physical_channel.name == "Dev1/ai1"
    with pytest.raises(nidaqmx.errors.DaqError) as twice:
        task.ai_channels.add_ai_voltage_chan("Dev1/ai1")
    assert twice.value.error_code == -200489  # the channel is in the task already
    task.close()


def test_a_finite_read_before_start_starts_reads_the_worlds_samples_and_stops():
    world, truth = World(), World()
    for generator in (world.generator, truth.generator):
        generator.sine(10.4, 1.0)
    task = card(world).task()
    task.ai_channels.add_ai_voltage_chan("Dev1/ai0:2", min_val=-10.0, max_val=10.0)
    task.timing.cfg_samp_clk_timing(1000.0, samps_per_chan=250)  # FINITE by default
    data = np.array(task.read(READ_ALL_AVAILABLE))
    np.testing.assert_array_equal(data, truth.advance_samples(250).volts.T)
    assert task.is_task_done()
    again = np.array(task.read(number_of_samples_per_channel=100))  # a new acquisition
    np.testing.assert_array_equal(again, truth.advance_samples(100).volts.T)
    task.close()


def test_a_continuous_read_before_start_is_one_acquisition_per_read():
    world = World()
    task = card(world).task()
    task.ai_channels.add_ai_voltage_chan("Dev1/ai2")
    task.timing.cfg_samp_clk_timing(1000.0, sample_mode=AcquisitionType.CONTINUOUS)
    assert len(task.read(number_of_samples_per_channel=10)) == 10
    assert task.is_task_done()  # stopped again after the read, as DAQmx does
    task.in_stream.auto_start = False
    with pytest.raises(nidaqmx.errors.DaqReadError) as refused:
        task.read()
    assert refused.value.error_code == -200473
    task.close()


@pytest.mark.parametrize(
    ("rate", "samples", "buffer"),
    [(50.0, 100, 1_000), (1000.0, 100, 10_000), (1000.0, 50_000, 50_000), (20_000.0, 1, 100_000)],
)
def test_a_continuous_buffer_is_the_larger_of_samps_per_chan_and_ni_s_default(
    rate, samples, buffer
):
    task = card().task()
    task.ai_channels.add_ai_voltage_chan("Dev1/ai0")
    task.timing.cfg_samp_clk_timing(
        rate, sample_mode=AcquisitionType.CONTINUOUS, samps_per_chan=samples
    )
    assert task.in_stream.input_buf_size == buffer
    task.in_stream.input_buf_size = 123
    assert task.in_stream.input_buf_size == 123
    task.close()


def test_what_is_not_modelled_says_so_and_names_the_call():
    task = card().task()
    task.ai_channels.add_ai_voltage_chan("Dev1/ai0")
    with pytest.raises(nidaqmx.errors.DaqError) as function:
        task.ai_channels.add_ai_thrmcpl_chan("Dev1/ai1")
    assert function.value.error_code == -209876
    assert "add_ai_thrmcpl_chan" in str(function.value) and "not modelled" in str(function.value)
    with pytest.raises(nidaqmx.errors.DaqError) as value:
        task.in_stream.offset = 5
    assert value.value.error_code == -200077 and "not modelled" in str(value.value)
    with pytest.raises(nidaqmx.errors.DaqError) as unknown:
        task.ai_channels[0].ai_coupling  # noqa: B018 - reading it is the test
    assert unknown.value.error_code == -200452 and "ai_coupling" in str(unknown.value)
    task.close()


def test_a_runner_fed_card_delivers_the_worlds_samples_gap_free_and_decimated():
    world, truth = World(), World()
    device = card(world, runner_fed=True)
    runner = WorldRunner(world, device.device.lock, 5.0, on_samples=device.device.record)
    runner.start()
    try:
        full, half = device.task("full"), device.task("half")
        for task, rate in ((full, 1000.0), (half, 500.0)):
            task.ai_channels.add_ai_voltage_chan("Dev1/ai0:1")
            task.timing.cfg_samp_clk_timing(rate, sample_mode=AcquisitionType.CONTINUOUS)
        buffer = np.zeros((2, 100))
        full.start()
        start = full._interpreter.tasks[full._handle].acquisition.start
        reader, got = AnalogMultiChannelReader(full.in_stream), []
        for _ in range(5):
            reader.read_many_sample(buffer, 100)
            got.append(buffer.copy())
        full.stop()
        half.start()
        second = half._interpreter.tasks[half._handle].acquisition.start
        every_other = np.array(half.read(number_of_samples_per_channel=50))
        half.stop()
    finally:
        runner.stop()
    truth.advance_samples(start)
    # the same seed's samples (to rounding: the world was cut into other advances)
    np.testing.assert_allclose(
        np.hstack(got), truth.advance_samples(500).volts[:, :2].T, atol=1e-12
    )
    truth.advance_samples(second - truth.sample_index)
    np.testing.assert_allclose(every_other, truth.advance_samples(100).volts[::2, :2].T, atol=1e-12)


def test_a_rate_the_world_cannot_divide_is_refused_naming_it():
    task = card(runner_fed=True).task()
    task.ai_channels.add_ai_voltage_chan("Dev1/ai0")
    task.timing.cfg_samp_clk_timing(300.0, sample_mode=AcquisitionType.CONTINUOUS)
    with pytest.raises(nidaqmx.errors.DaqError) as refused:
        task.start()
    assert refused.value.error_code == -200077 and "300 Hz" in str(refused.value)
    task.close()


def test_a_childs_tasks_are_cleared_when_it_goes_and_the_card_is_free_again(monkeypatch):
    simulated = card()
    server = DriverServer(simulated.interpreter).start()
    for variable, value in server.environment().items():
        monkeypatch.setenv(variable, value)
    monkeypatch.setattr(client, "_link", None)
    try:
        remote = client.RemoteInterpreter()
        handle, _ = remote.create_task("from a child")
        remote.create_ai_voltage_chan(handle, "Dev1/ai0", "", -1, -5.0, 5.0, 10348, "")
        remote.start_task(handle)
        assert list(simulated.interpreter.tasks) == [handle]
        for connection in remote._link._free:
            connection.close()
        deadline = time.monotonic() + 5.0
        while simulated.interpreter.tasks and time.monotonic() < deadline:
            time.sleep(0.01)
        assert simulated.interpreter.tasks == {}
        task = simulated.task("next")  # the input is no longer reserved
        task.ai_channels.add_ai_voltage_chan("Dev1/ai0")
        task.start()
        task.close()
    finally:
        server.stop()


def test_a_wrong_key_is_refused_before_anything_is_read():
    server = DriverServer(card().interpreter).start()
    try:
        host, port = server.address.split(":")
        from multiprocessing import AuthenticationError
        from multiprocessing.connection import Client

        with pytest.raises(AuthenticationError):
            Client((host, int(port)), authkey=os.urandom(32))
    finally:
        server.stop()


def test_every_n_samples_callbacks_come_on_a_thread_of_their_own():
    world = World()
    device = card(world, runner_fed=True)
    runner = WorldRunner(world, device.device.lock, 10.0, on_samples=device.device.record)
    runner.start()
    seen: list[tuple] = []
    enough = threading.Event()
    task = device.task()
    task.ai_channels.add_ai_voltage_chan("Dev1/ai0")
    task.timing.cfg_samp_clk_timing(1000.0, sample_mode=AcquisitionType.CONTINUOUS)

    def callback(handle, kind, count, data):
        seen.append((kind, count, len(task.read(number_of_samples_per_channel=count)), data))
        if len(seen) == 4:
            enough.set()
        return 0

    try:
        task.register_every_n_samples_acquired_into_buffer_event(50, callback)
        task.start()
        assert enough.wait(10.0)
        task.stop()
    finally:
        runner.stop()
        task.close()
    assert seen[:4] == [(1, 50, 50, None)] * 4


def test_a_childs_events_pending_at_a_stop_are_dropped_as_daqmx_drops_them(monkeypatch):
    world = World()
    simulated = card(world, runner_fed=True)
    runner = WorldRunner(world, simulated.device.lock, 1.0, on_samples=simulated.device.record)
    server = DriverServer(simulated.interpreter).start()
    for variable, value in server.environment().items():
        monkeypatch.setenv(variable, value)
    monkeypatch.setattr(client, "_link", None)
    calls = []

    def slow(handle, kind, count, data):  # 10 events a second come, 5 a second are handled
        calls.append(time.monotonic())
        time.sleep(0.2)
        return 0

    runner.start()
    try:
        remote = client.RemoteInterpreter()
        handle, _ = remote.create_task("")
        remote.create_ai_voltage_chan(handle, "Dev1/ai0", "", -1, -5.0, 5.0, 10348, "")
        remote.cfg_samp_clk_timing(handle, 1000.0, "", 10280, 10123, 1000)
        remote.register_every_n_samples_event(handle, 1, 100, 0, slow, None)
        remote.start_task(handle)
        time.sleep(1.0)
        remote.stop_task(handle)
        stopped = len(calls)
        time.sleep(1.0)
        remote.clear_task(handle)
    finally:
        runner.stop()
        server.stop()
    assert stopped >= 3 and len(calls) - stopped <= 1  # at most the one in flight


def test_the_messages_to_a_child_are_data_and_arrays_only():
    sender, receiver = multiprocessing.Pipe()
    filled = np.arange(6, dtype=np.float64).reshape(2, 3) / 7.0
    wire.send(sender, ("read_analog_f64", (3, 0.1, np.float64(2.5), filled), None, True))
    name, (count, timeout, value, array), nothing, flag = wire.receive(receiver)
    assert (name, count, timeout, value, nothing, flag) == (
        "read_analog_f64",
        3,
        0.1,
        2.5,
        None,
        True,
    )
    np.testing.assert_array_equal(array, filled)  # every bit of every float
    header = json.dumps({"array": 0, "dtype": "object", "shape": [1]}).encode()
    sender.send_bytes(len(header).to_bytes(4, "big") + header + bytes(8))
    with pytest.raises(ValueError, match="malformed"):
        wire.receive(receiver)
    with pytest.raises(ValueError, match="object"):
        wire.send(sender, np.array([None]))
