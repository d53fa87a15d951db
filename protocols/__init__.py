"""Experiment protocols of the rig (thesis Chapter 5 and Appendix C)."""

from labgyro._version import package_version

__version__ = package_version()
