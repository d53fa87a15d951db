"""Simulated instruments of the rig, driven by the ring model in ``labgyro.ring``.

``world`` couples table, generator, shaker, ring and probes on one clock (settings in
``config``); ``daq_sim`` and ``shaker_sim`` put the world behind the driver interfaces.
See manuals/simulators.md.
"""

from labgyro._version import package_version

__version__ = package_version()
