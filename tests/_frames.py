"""How many frames a run has committed, read without opening its HDF5 file.

A test that watches a run in another process must not open the HDF5 file while that process
writes it: HDF5 without SWMR gives no guarantee to such a reader, and a torn read can crash the
reading process later (a pytest worker lost that way in CI). The run's XDMF index is rewritten
atomically (write + rename) after every committed frame, so counting its time values is safe.
"""

from __future__ import annotations

import os


def committed_frames(h5_path) -> int:
    xdmf = os.path.splitext(os.fspath(h5_path))[0] + ".xdmf"
    try:
        with open(xdmf) as fh:
            return fh.read().count("<Time Value=")
    except FileNotFoundError:
        return 0
