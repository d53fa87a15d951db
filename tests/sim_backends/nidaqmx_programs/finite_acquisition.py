"""A finite acquisition, written from nidaqmx-python's documentation.

Sources: the package README's "Usage" (``task.read()`` and
``number_of_samples_per_channel``; ``System.local()``, ``system.devices['Dev1']``,
``device.ai_physical_chans['ai0']``, ``ai_term_cfgs``), the examples
``analog_in/voltage_acq_int_clk.py`` (``cfg_samp_clk_timing(..., FINITE, samps_per_chan)``
then ``task.read(READ_ALL_AVAILABLE)``) and ``analog_in/ai_voltage_acq_int_clk.py``
(start, read, stop), and the API reference of ``Task``, ``AIChannel``, ``Timing``,
``InStream`` and ``nidaqmx.errors``. The generator is set first (7 Hz, 2 Vpp on 0.5 V),
so the excitation reference on Dev1/ai2 carries a known signal.
"""

import nidaqmx
import nidaqmx.system
import numpy as np
from ds345 import generator
from nidaqmx.constants import (
    READ_ALL_AVAILABLE,
    AcquisitionType,
    TerminalConfiguration,
    UsageTypeAI,
)
from nidaqmx.errors import DaqError, DaqReadError
from nidaqmx.task.channels import AIChannel
from tally import Tally

tally = Tally()
generator("FREQ 7", "AMPL 2.0VP", "OFFS 0.5")
measured = {}

with tally("README: one sample of one channel is a float"), nidaqmx.Task() as task:
    task.ai_channels.add_ai_voltage_chan("Dev1/ai2")
    assert isinstance(task.read(), float)

with (
    tally("README: number_of_samples_per_channel=2 of one channel is a list of two floats"),
    nidaqmx.Task() as task,
):
    task.ai_channels.add_ai_voltage_chan("Dev1/ai2")
    two = task.read(number_of_samples_per_channel=2)
    assert isinstance(two, list) and len(two) == 2 and isinstance(two[0], float)

with nidaqmx.Task() as task:
    with tally("a range of physical channels gives one AIChannel object of three channels"):
        channels = task.ai_channels.add_ai_voltage_chan("Dev1/ai0:2", min_val=-10.0, max_val=10.0)
        assert isinstance(channels, AIChannel) and len(channels) == 3
        assert task.channel_names == ["Dev1/ai0", "Dev1/ai1", "Dev1/ai2"]
    with tally("channel properties: range, measurement type, physical channel, terminal"):
        assert channels.ai_max == 10.0 and channels.ai_min == -10.0
        assert task.ai_channels[0].ai_meas_type == UsageTypeAI.VOLTAGE
        assert task.ai_channels["Dev1/ai1"].physical_channel.name == "Dev1/ai1"
        assert isinstance(task.ai_channels[2].ai_term_cfg, TerminalConfiguration)
    with tally("one sample of three channels is a list of three floats"):
        sample = task.read()
        assert isinstance(sample, list) and len(sample) == 3 and isinstance(sample[0], float)
    with tally("cfg_samp_clk_timing(rate) defaults to a finite acquisition of 1000 samples"):
        task.timing.cfg_samp_clk_timing(1000.0)
        assert task.timing.samp_quant_samp_mode == AcquisitionType.FINITE
        assert task.timing.samp_quant_samp_per_chan == 1000
        assert task.timing.samp_clk_rate == 1000.0
        assert task.in_stream.input_buf_size == 1000
    with tally("READ_ALL_AVAILABLE of a finite task reads all of it, starting the task"):
        data = task.read(READ_ALL_AVAILABLE)
        assert len(data) == 3 and all(len(row) == 1000 for row in data)
        measured["excitation"] = data[2]
    with tally("a task the read started is done after its last sample"):
        assert task.is_task_done()
    with tally("start, then reads of 400 and 600 samples per channel"):
        task.start()
        first = task.read(number_of_samples_per_channel=400)
        second = task.read(number_of_samples_per_channel=600)
        assert [len(first[0]), len(second[2])] == [400, 600]
    with tally("wait_until_done, is_task_done, the in_stream counts"):
        task.wait_until_done(timeout=5.0)
        assert task.is_task_done()
        assert task.in_stream.total_samp_per_chan_acquired == 1000
        assert task.in_stream.avail_samp_per_chan == 0
    with tally.raises("a read past the end of the finite acquisition", DaqReadError, -200278):
        task.read(number_of_samples_per_channel=1)
    task.stop()
    with tally.raises("a read of 1001 samples of a 1000-sample acquisition", DaqReadError, -200278):
        task.read(number_of_samples_per_channel=1001)

with tally("an input range clips the signal as the card does"), nidaqmx.Task() as task:
    task.ai_channels.add_ai_voltage_chan("Dev1/ai2", min_val=-0.5, max_val=0.5)
    task.timing.cfg_samp_clk_timing(1000.0, sample_mode=AcquisitionType.FINITE, samps_per_chan=300)
    clipped = np.array(task.read(READ_ALL_AVAILABLE))
    measured["clipped"] = [float(clipped.min()), float(clipped.max())]

with (
    tally.raises("an input range beyond the card's largest", DaqError, -200077),
    nidaqmx.Task() as task,
):
    task.ai_channels.add_ai_voltage_chan("Dev1/ai0", max_val=20.0)
with (
    tally.raises("a physical channel the device does not have", DaqError, -200170),
    nidaqmx.Task() as task,
):
    task.ai_channels.add_ai_voltage_chan("Dev1/ai9")
with tally.raises("a device that does not exist", DaqError, -200220), nidaqmx.Task() as task:
    task.ai_channels.add_ai_voltage_chan("Dev7/ai0")

with nidaqmx.Task() as task:
    task.ai_channels.add_ai_voltage_chan("Dev1/ai0")
    with tally.raises("a trigger, which the simulated card does not model", DaqError, -209876):
        task.triggers.start_trigger.cfg_dig_edge_start_trig("/Dev1/PFI0")
    with tally.raises("a property it does not model", DaqError, -200452):
        task.in_stream.input_onbrd_buf_size  # noqa: B018 - reading the property is the test
    with tally.raises("a channel type it does not model", DaqError, -209876):
        task.ai_channels.add_ai_thrmcpl_chan("Dev1/ai1")

with tally("README: System.local(), its driver version, devices and physical channels"):
    system = nidaqmx.system.System.local()
    measured["driver_version"] = list(system.driver_version)
    measured["devices"] = [device.name for device in system.devices]
    device = system.devices["Dev1"]
    assert device == nidaqmx.system.Device("Dev1")
    measured["ai_physical_chans"] = [channel.name for channel in device.ai_physical_chans]
    physical = device.ai_physical_chans["ai0"]
    assert physical == nidaqmx.system.PhysicalChannel("Dev1/ai0")
    measured["ai_term_cfgs"] = [configuration.name for configuration in physical.ai_term_cfgs]
    measured["product_type"] = device.product_type
    measured["is_simulated"] = device.is_simulated

tally.report(**measured)
