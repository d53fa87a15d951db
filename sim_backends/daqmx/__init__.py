"""A simulated NI-DAQmx driver under the real nidaqmx-python library, fed by the world.

- :mod:`~sim_backends.daqmx.device`: the card (wiring, buffers, clocks, the output);
- :mod:`~sim_backends.daqmx.task`: a task's channels, timing, state, reads, writes, events;
- :mod:`~sim_backends.daqmx.attributes`: the properties it answers, by DAQmx identifier;
- :mod:`~sim_backends.daqmx.interpreter`: the C API nidaqmx calls, on the card;
- :mod:`~sim_backends.daqmx.server` and :mod:`~sim_backends.daqmx.client`: the same driver
  served to another process (``labgyro sim run``), and ``dropin/``, what makes that
  process's ``import nidaqmx`` use it.
"""
