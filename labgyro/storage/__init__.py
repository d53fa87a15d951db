"""HDF5 files of labgyro: simulation results now, run files of the rig as they are built.

Every file is readable with plain h5py; see manuals/data-format.md.
"""
