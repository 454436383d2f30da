"""3D (or 2D) solids given by an inside test: a shell of dummy particles below the surface, mass properties.

``solid_shell(inside, lo, hi, dx, layers)`` keeps the cell-centred lattice points of the box [lo, hi]
that are inside the solid and within ``layers`` dx of its surface (a point is in the shell when a point
``layers`` dx away along one of the axis or diagonal directions is outside): the dummy particles of the
Adami et al. (2012) wall BC for a body whose fluid side needs a kernel support of particles. The surface
is a lattice staircase (fine for curved shapes at dx << their radius; 2D polygons have the smoother
``polygon_layers``). ``solid_properties`` integrates volume, centroid and the inertia tensor per unit
density on a fine lattice.
"""

from __future__ import annotations

import itertools

import numpy as np

from ._lattice import lattice


def _directions(dim: int) -> np.ndarray:
    dirs = [np.array(d, np.float64) for d in itertools.product((-1, 0, 1), repeat=dim) if any(d)]
    return np.array([d / np.linalg.norm(d) for d in dirs])


def solid_shell(inside, lo, hi, dx: float, layers: int) -> np.ndarray:
    """Lattice points [N, d] inside the solid within ``layers`` dx of its surface (see the module docstring)."""
    x = lattice(lo, hi, dx)
    x = x[inside(x)]
    if not len(x):
        raise ValueError(f"solid: no lattice point of spacing {dx} inside the solid; use a smaller dx")
    depth = layers * dx
    shell = np.zeros(len(x), bool)
    for d in _directions(x.shape[1]):
        shell |= ~inside(x + depth * d)
    return x[shell]


def solid_properties(inside, lo, hi, dx: float) -> tuple[float, np.ndarray, np.ndarray]:
    """(volume, centroid [d], inertia tensor per unit density about the centroid [d, d]) on a lattice of dx."""
    x = lattice(lo, hi, dx)
    x = x[inside(x)]
    dv = dx ** x.shape[1]
    vol = len(x) * dv
    c = x.mean(axis=0)
    r = x - c
    if x.shape[1] == 2:
        return vol, c, np.array([[np.sum(r * r) * dv]])
    inertia = (np.eye(3) * np.sum(r * r) - r.T @ r) * dv
    return vol, c, inertia
