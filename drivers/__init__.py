"""Instrument interfaces and hardware drivers of the gyroscope rig.

Will hold ``interfaces`` (RateTable, FunctionGenerator, Shaker, DAQ and their errors),
``transport`` and the drivers of the Aerosmith 1291BR, SRS DS345, KCF shaker and NI DAQ
(see manuals and ARCHITECTURE). Imports nothing from the numerics beyond numpy.
"""

from labgyro._version import package_version

__version__ = package_version()
