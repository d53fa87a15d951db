"""Simulated instruments of the rig, driven by the ring model in ``labgyro.ring``."""

from labgyro._version import package_version

__version__ = package_version()
