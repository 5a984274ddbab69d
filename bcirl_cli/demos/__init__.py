"""Demonstrations: the HDF5 layout with its checks (hdf5.py) and Minari import/export."""
