"""The ring's natural frequency from the antinode probe, read with nidaqmx: a ring-down.

Run it on the simulated rig (manuals/user-guide.md, "Your own nidaqmx program"):

    labgyro sim run -- python manuals/examples/nidaqmx_ring.py

The DS345 (served at ``$LABGYRO_SIM_GENERATOR``; its commands end with LF, its replies
with CR) drives the ring at 9.8 Hz, off its resonance, for a second and then drops to
its minimum output: what the ring does next is its free vibration, at its own natural
frequency. The acquisition is nidaqmx-python's finite acquisition
(examples/analog_in/voltage_acq_int_clk.py) of the antinode probe, Dev1/ai0 in the
default rig file; on the real rig the same program runs with NI-DAQmx installed.
"""

import os
import time

import nidaqmx
import numpy as np
import serial
from nidaqmx.constants import READ_ALL_AVAILABLE, AcquisitionType

RATE = 1000.0  # samples per second
SAMPLES = 3000  # three seconds of ring-down

with serial.serial_for_url(
    os.environ["LABGYRO_SIM_GENERATOR"], baudrate=9600, stopbits=2, timeout=5
) as ds345:
    ds345.write(b"FREQ 9.8\nAMPL 5.0VP\n")
    time.sleep(1.0)  # the ring takes up the drive
    ds345.write(b"AMPL 0.01VP\nAMPL?\n")  # the minimum output: the ring rings down
    ds345.read_until(b"\r")

with nidaqmx.Task() as task:
    task.ai_channels.add_ai_voltage_chan("Dev1/ai0", min_val=-10.0, max_val=10.0)
    task.timing.cfg_samp_clk_timing(
        RATE, sample_mode=AcquisitionType.FINITE, samps_per_chan=SAMPLES
    )
    volts = np.array(task.read(READ_ALL_AVAILABLE))

padded = 16 * volts.size  # zero-padded: the peak to 1/48 Hz
spectrum = np.abs(np.fft.rfft((volts - volts.mean()) * np.hanning(volts.size), n=padded))
peak = np.fft.rfftfreq(padded, 1.0 / RATE)[spectrum.argmax()]
print(f"antinode probe Dev1/ai0: {volts.size} samples, ring-down at {peak:.2f} Hz")
