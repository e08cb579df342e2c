"""Run files (HDF5, written atomically)."""
