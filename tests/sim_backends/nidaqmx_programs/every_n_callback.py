"""Callback-driven acquisition, written from nidaqmx-python's documentation.

Sources: the example ``analog_in/cont_voltage_acq_int_clk_every_n_samples_event.py`` (a
callback ``(task_handle, every_n_samples_event_type, number_of_samples, callback_data)``
returning 0 that reads its samples, registered with
``register_every_n_samples_acquired_into_buffer_event``), and the API reference of
``Task.register_every_n_samples_acquired_into_buffer_event`` (None unregisters) and
``Task.register_done_event`` (``(task_handle, status, callback_data)``). The generator
is set first (5 Hz, 1 Vpp) for the excitation reference.
"""

import threading
import time

import nidaqmx
from ds345 import generator
from nidaqmx.constants import AcquisitionType
from nidaqmx.errors import DaqError
from tally import Tally

tally = Tally()
generator("FREQ 5", "AMPL 1.0VP", "OFFS 0")
measured = {"events": 0, "excitation": []}
done = threading.Event()

with nidaqmx.Task() as task:

    def callback(task_handle, every_n_samples_event_type, number_of_samples, callback_data):
        """Read the samples the event announces."""
        data = task.read(number_of_samples_per_channel=number_of_samples)
        measured["events"] += 1
        measured["excitation"] += data[1]
        measured["event_type"] = every_n_samples_event_type
        measured["number_of_samples"] = number_of_samples
        return 0

    task.ai_channels.add_ai_voltage_chan("Dev1/ai0")
    task.ai_channels.add_ai_voltage_chan("Dev1/ai2")
    task.timing.cfg_samp_clk_timing(
        1000.0, sample_mode=AcquisitionType.CONTINUOUS, samps_per_chan=50
    )
    with tally("register an every-100-samples callback, start"):
        task.register_every_n_samples_acquired_into_buffer_event(100, callback)
        task.start()
    with tally("the callbacks come while the main thread sleeps"):
        deadline = time.monotonic() + 30.0  # 1.2 s of acquisition, on a loaded machine too
        while measured["events"] < 5 and time.monotonic() < deadline:
            time.sleep(0.05)
        assert measured["events"] >= 5
    with tally.raises("a second registration of the same event", DaqError, -200966):
        task.register_every_n_samples_acquired_into_buffer_event(100, callback)
    task.stop()
    with tally("unregister with None; no more callbacks"):
        task.register_every_n_samples_acquired_into_buffer_event(100, None)
        time.sleep(0.3)  # a callback already running when the task stopped finishes
        seen = measured["events"]
        task.start()
        time.sleep(0.3)
        task.stop()
        assert measured["events"] == seen

with nidaqmx.Task() as task:

    def finished(task_handle, status, callback_data):
        """Note the end of the finite acquisition."""
        measured["done_status"] = status
        done.set()
        return 0

    task.ai_channels.add_ai_voltage_chan("Dev1/ai1")
    task.timing.cfg_samp_clk_timing(1000.0, samps_per_chan=200)
    with tally("a done event at the end of a finite acquisition"):
        task.register_done_event(finished)
        task.start()
        assert done.wait(5.0)
        assert len(task.read(number_of_samples_per_channel=200)) == 200

tally.report(**measured)
