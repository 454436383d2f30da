"""Host-side input/output: HDF5 frames and PNG pictures."""
