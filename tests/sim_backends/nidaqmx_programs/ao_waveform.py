"""Analog output, written from nidaqmx-python's documentation, read back inside the card.

Sources: the README's ``task.write([1.1, 2.2, 3.3, 4.4, 5.5], auto_start=True)`` (returns
5), the examples ``analog_out/cont_gen_voltage_wfm_int_clk.py`` (a sine written, then
CONTINUOUS generation started) and ``analog_out/gen_voltage_wfm_int_clk.py`` (a finite
generation, ``wait_until_done``), and the API reference of
``AnalogSingleChannelWriter.write_many_sample`` / ``write_one_sample``, ``OutStream``
and ``DaqWriteError``. What the output plays is read back on the internal channel
``Dev1/_ao0_vs_aognd`` (NI's X and M Series "internal channels": ao0 measured against
AO ground), as one checks a card's output without wiring.
"""

import nidaqmx
import numpy as np
from nidaqmx.constants import READ_ALL_AVAILABLE, AcquisitionType, RegenerationMode
from nidaqmx.errors import DaqError, DaqWriteError
from nidaqmx.stream_writers import AnalogSingleChannelWriter
from tally import Tally

tally = Tally()
measured = {}


def read_back(samples: int) -> list[float]:
    """``samples`` of the output, measured inside the card at 1 kHz."""
    with nidaqmx.Task() as monitor:
        monitor.ai_channels.add_ai_voltage_chan("Dev1/_ao0_vs_aognd", min_val=-10.0, max_val=10.0)
        monitor.timing.cfg_samp_clk_timing(
            1000.0, sample_mode=AcquisitionType.FINITE, samps_per_chan=samples
        )
        return monitor.read(READ_ALL_AVAILABLE)


with (
    tally("README: five values written on demand; the last one stays"),
    nidaqmx.Task() as task,
):
    task.ao_channels.add_ao_voltage_chan("Dev1/ao0")
    assert task.write([1.1, 2.2, 3.3, 4.4, 5.5], auto_start=True) == 5
    measured["held"] = read_back(20)

with nidaqmx.Task() as task:
    with tally("a 10 Hz sine of 1 V written, then continuous generation started"):
        task.ao_channels.add_ao_voltage_chan("Dev1/ao0", min_val=-2.0, max_val=2.0)
        task.timing.cfg_samp_clk_timing(1000.0, sample_mode=AcquisitionType.CONTINUOUS)
        sine = np.sin(2.0 * np.pi * 10.0 * np.arange(1000) / 1000.0)
        writer = AnalogSingleChannelWriter(task.out_stream, auto_start=False)
        assert writer.write_many_sample(sine) == 1000
        task.start()
    with tally("the output stream: buffer of what was written, regeneration"):
        assert task.out_stream.output_buf_size == 1000
        assert task.out_stream.regen_mode == RegenerationMode.ALLOW_REGENERATION
    with tally("the output read back inside the card"):
        measured["sine"] = read_back(2000)
    with tally("a continuous generation is not done"):
        assert not task.is_task_done()
    task.stop()
    with tally("a stopped output holds its value"):
        measured["after_stop"] = read_back(50)

with (
    tally.raises("data beyond the channel's range", DaqWriteError, -200561),
    nidaqmx.Task() as task,
):
    task.ao_channels.add_ao_voltage_chan("Dev1/ao0", min_val=-1.0, max_val=1.0)
    task.write([0.0, 1.5], auto_start=True)
with tally.raises("an output the device does not have", DaqError, -200170), nidaqmx.Task() as task:
    task.ao_channels.add_ao_voltage_chan("Dev1/ao3")
with (
    tally.raises("two channels of data for a one-channel task", DaqError, -200524),
    nidaqmx.Task() as task,
):
    task.ao_channels.add_ao_voltage_chan("Dev1/ao0")
    task.write([[0.0, 0.1], [0.2, 0.3]])

with nidaqmx.Task() as task:
    with tally("a finite ramp of 300 samples: wait_until_done, then done"):
        task.ao_channels.add_ao_voltage_chan("Dev1/ao0")
        task.timing.cfg_samp_clk_timing(
            1000.0, sample_mode=AcquisitionType.FINITE, samps_per_chan=300
        )
        task.write(np.linspace(0.0, 3.0, 300), auto_start=True)
        task.wait_until_done(timeout=5.0)
        assert task.is_task_done()
        task.stop()
    measured["after_ramp"] = read_back(20)

with nidaqmx.Task() as task:
    with tally("AnalogSingleChannelWriter.write_one_sample on an on-demand task"):
        task.ao_channels.add_ao_voltage_chan("Dev1/ao0")
        AnalogSingleChannelWriter(task.out_stream, auto_start=True).write_one_sample(-0.75)
    measured["one_sample"] = read_back(20)

tally.report(**measured)
