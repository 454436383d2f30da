"""Dummy wall particles around a rectangular tank (Adami et al. 2012 wall layers)."""

from __future__ import annotations

import math

import numpy as np

from ..geometry import lattice


def wall_layers_needed(kappa: float, h_ratio: float) -> int:
    """Layers so that a fluid particle at the wall has a full kernel support: ceil(kappa h / dx)."""
    return int(math.ceil(kappa * h_ratio - 1e-9))


def tank_walls(lo, hi, dx: float, layers: int, *, open_top: bool = True, open_axes=()) -> np.ndarray:
    """Wall particles in a shell of ``layers`` * dx around the box [lo, hi] ([M, d]).

    The fluid region [lo, hi] is left empty; ``open_top`` leaves the last axis open upwards
    (no lid); axes in ``open_axes`` (periodic ones) get no walls.
    """
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    d = lo.size
    pad = layers * dx
    wlo = np.array([lo[a] if a in open_axes else lo[a] - pad for a in range(d)])
    whi = np.array([hi[a] if a in open_axes else hi[a] + pad for a in range(d)])
    if open_top:
        whi[-1] = hi[-1]
    x = lattice(wlo, whi, dx)
    eps = 1e-9 * dx
    inside = np.all((x > lo - eps) & (x < hi + eps), axis=1)
    return x[~inside]
