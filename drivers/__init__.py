"""Instrument interfaces and hardware drivers of the gyroscope rig.

``interfaces`` holds RateTable, FunctionGenerator, Shaker, DAQ, the data they exchange
and their errors; ``transport`` the line-oriented serial transport; ``aerosmith_1291br``,
``srs_ds345``, ``kcf_shaker`` and ``ni_daq`` the drivers (see manuals/drivers.md).
Imports nothing from the numerics beyond numpy.
"""

from labgyro._version import package_version

__version__ = package_version()
