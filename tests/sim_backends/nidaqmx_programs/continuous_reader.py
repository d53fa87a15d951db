"""A continuous acquisition read with stream readers, written from nidaqmx-python's documentation.

Sources: the examples ``analog_in/cont_voltage_acq_int_clk.py`` (CONTINUOUS,
``samps_per_chan``, start, reads in a loop, stop), the README's advice to use
``nidaqmx.stream_readers`` with preallocated NumPy arrays, and the API reference of
``AnalogMultiChannelReader.read_many_sample`` / ``read_one_sample``,
``AnalogSingleChannelReader``, ``InStream`` (``avail_samp_per_chan``,
``input_buf_size``) and ``DaqReadError``. NI's documentation of the buffer ("How Is
Buffer Size Determined?") gives the continuous buffer: 10 kS at 101 S/s-10 kS/s.
The generator is set first (11 Hz, 4 Vpp, no offset) for the excitation reference.
"""

import time

import nidaqmx
import numpy as np
from ds345 import generator
from nidaqmx.constants import READ_ALL_AVAILABLE, AcquisitionType
from nidaqmx.errors import DaqReadError
from nidaqmx.stream_readers import AnalogMultiChannelReader, AnalogSingleChannelReader
from tally import Tally

tally = Tally()
generator("FREQ 11", "AMPL 4.0VP", "OFFS 0")
measured = {}
blocks = []

with nidaqmx.Task() as task:
    task.ai_channels.add_ai_voltage_chan("Dev1/ai0:2")
    with tally("CONTINUOUS timing; the buffer is the larger of samps_per_chan and 10 kS"):
        task.timing.cfg_samp_clk_timing(
            1000.0, sample_mode=AcquisitionType.CONTINUOUS, samps_per_chan=1000
        )
        assert task.in_stream.input_buf_size == 10_000
    reader = AnalogMultiChannelReader(task.in_stream)
    task.start()
    with tally("ten blocks of 100 samples into a preallocated (3 x 100) array"):
        buffer = np.zeros((3, 100))
        for _ in range(10):
            assert reader.read_many_sample(buffer, number_of_samples_per_channel=100) == 100
            blocks.append(buffer.copy())
        measured["excitation"] = np.hstack(blocks)[2].tolist()
    with tally("read_one_sample into a (3,) array"):
        one = np.zeros(3)
        reader.read_one_sample(one)
        assert np.all(np.isfinite(one))
    with tally("avail_samp_per_chan grows while the task runs; READ_ALL_AVAILABLE reads them"):
        time.sleep(0.3)
        available = task.in_stream.avail_samp_per_chan
        everything = task.read(number_of_samples_per_channel=READ_ALL_AVAILABLE)
        assert 200 <= available <= 10_000 and len(everything) == 3
        assert len(everything[0]) >= available
        measured["available"] = available
    with tally("a continuous task is not done"):
        assert not task.is_task_done()
    with tally.raises("samples that cannot come within the timeout", DaqReadError, -200284):
        reader.read_many_sample(np.zeros((3, 2000)), 2000, timeout=0.05)
    task.stop()

with nidaqmx.Task() as task:
    task.ai_channels.add_ai_voltage_chan("Dev1/ai0")
    task.timing.cfg_samp_clk_timing(1000.0, sample_mode=AcquisitionType.CONTINUOUS)
    single = AnalogSingleChannelReader(task.in_stream)
    with tally("AnalogSingleChannelReader: 250 samples into a (250,) array, then one"):
        task.start()
        samples = np.zeros(250)
        assert single.read_many_sample(samples, number_of_samples_per_channel=250) == 250
        assert isinstance(single.read_one_sample(), float)
        task.stop()
    with tally("a smaller buffer by input_buf_size"):
        task.in_stream.input_buf_size = 100
        assert task.in_stream.input_buf_size == 100
    with tally.raises("a reader that falls a buffer behind loses samples", DaqReadError, -200279):
        task.start()
        time.sleep(1.0)
        single.read_many_sample(np.zeros(10), number_of_samples_per_channel=10)
    with tally.raises(
        "and every read after it, until the task is restarted", DaqReadError, -200279
    ):
        single.read_many_sample(np.zeros(10), number_of_samples_per_channel=10)
    task.stop()
    with tally("a restarted task reads again"):
        task.start()
        assert single.read_many_sample(np.zeros(10), number_of_samples_per_channel=10) == 10
        task.stop()

tally.report(**measured)
