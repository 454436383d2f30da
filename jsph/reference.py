"""Access to the published validation data in ``../shared/reference`` (read-only, host side).

The folder is found from ``$JSPH_REFERENCE``, else ``<repo>/../shared/reference``, else
``./shared/reference``. Every CSV starts with '#' provenance lines, then a header row.
"""

from __future__ import annotations

import csv
import os

import numpy as np


def reference_dir() -> str:
    candidates = [os.environ.get("JSPH_REFERENCE", "")]
    here = os.path.dirname(os.path.abspath(__file__))
    candidates += [os.path.join(here, "..", "..", "shared", "reference"), os.path.join("..", "shared", "reference"),
                   os.path.join("shared", "reference")]
    for c in candidates:
        if c and os.path.isdir(c):
            return os.path.abspath(c)
    raise FileNotFoundError("reference data not found: set JSPH_REFERENCE to the shared/reference folder")


def read(relpath: str) -> dict:
    """Columns of a reference CSV as arrays (floats where every value is numeric)."""
    path = os.path.join(reference_dir(), relpath)
    with open(path, newline="") as f:
        lines = [ln for ln in f.read().splitlines() if ln.strip() and not ln.startswith("#")]
    rows = list(csv.reader(lines))
    header, body = rows[0], rows[1:]
    out = {}
    for k, name in enumerate(header):
        vals = [r[k] if k < len(r) else "" for r in body]
        try:
            out[name.strip()] = np.array([float(v) if v.strip() else np.nan for v in vals])
        except ValueError:
            out[name.strip()] = np.array(vals)
    return out
