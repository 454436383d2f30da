"""Host-side input/output (never inside jit): HDF5 frames (``hdf5``), the ParaView XDMF index (``xdmf``),
the VTU/.pvd export (``vtk``), pictures and animations (``plot``), case files (``case``), console messages
and the progress bar (``console``), foreign-file checks (``compat``), the ``jsph export|plot|animate``
commands (``commands``). Submodules are imported on use: ``import jsph.io`` loads none of them."""
