"""labgyro: the application core of a ring-type vibratory gyroscope laboratory.

Sub-packages: ``ring`` (the ring model), and, as the project grows, ``stochastic``,
``analysis``, ``storage`` and ``gui``. The pure numerics packages take and return SI
quantities (m, s, rad, rad/s, Hz, V) and do no I/O.
"""

from labgyro._version import package_version

__version__ = package_version()
