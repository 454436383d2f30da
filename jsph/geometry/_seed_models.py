"""The NNPS efficiency models of Shi et al. (2017): graded tensor-product lattices.

Slide "Efficiency comparison": 300 x 300 particles, Model 1 with dx from 0.002 to 0.01, Model 2
with dx from 0.001 to 0.1 (only water and boundary particles). The slides do not give the exact
layout, so this is our construction: the cell width along every axis grows geometrically from
``dx_min`` (first cell at ``lo``) to ``ratio * dx_min`` (last cell), the same law on each axis,
w_k = dx_min q^k, q = ratio^(1/(n_side - 1)), k = 0 .. n_side - 1. Particles sit at the cell
centres and their own spacing is (cell area)^(1/2) or (cell volume)^(1/3), so the spacing runs
from exactly dx_min (corner cell at lo) to exactly dx_max (corner cell at hi) and the volumes
tile the box exactly. Cells off the diagonal are anisotropic (aspect up to ``ratio``), which is
what makes Model 2 hard for a linked list with cell size 2 h_max — the point of the benchmark.
"""

from __future__ import annotations

import numpy as np

from ._checks import check_count, check_positive, check_ratio
from ._result import GradedSet

#: the seed's two models: number -> (ratio, dx_min); dx_max = ratio * dx_min
SEED_MODELS = {1: (5.0, 0.002), 2: (100.0, 0.001)}


def graded_widths(n: int, dx_min: float, ratio: float) -> np.ndarray:
    """n cell widths growing geometrically from dx_min to ratio*dx_min, [n]."""
    if n == 1:
        return np.array([dx_min])
    return dx_min * ratio ** (np.arange(n) / (n - 1))


def seed_nnps_model(ratio, n_side: int = 300, dx_min=None, *, dim: int = 2, lo=None) -> GradedSet:
    """Graded tensor-product lattice of ``n_side**dim`` particles (Shi et al. 2017 NNPS models).

    ratio   dx_max / dx_min (>= 1; 5 = Model 1, 100 = Model 2).
    n_side  particles per axis (300 in the seed; use ~100 in 3D: 300^3 is 27e6 particles).
    dx_min  smallest cell width; None -> the seed's value for its models (ratio 5: 0.002,
            ratio 100: 0.001) and 0.002 for any other ratio.
    dim     2 or 3.
    lo      corner of the box (default the origin); the box edge is sum_k w_k on every axis.

    Returns ``GradedSet(position [N, dim], spacing [N])`` with spacing = (prod_a w_a)^(1/dim)
    in [dx_min, ratio*dx_min]; particles are in C order over the axis indices. Callers apply
    h = 1.23 * spacing (cubic spline, the seed's 21 neighbours in 2D).
    """
    where = "seed_nnps_model"
    ratio = check_ratio(ratio, where=where)
    n_side = check_count(n_side, "n_side", where=where)
    if dim not in (2, 3):
        raise ValueError(f"{where}: dim must be 2 or 3, got {dim!r}")
    if dx_min is None:
        dx_min = {r: d for r, d in SEED_MODELS.values()}.get(ratio, 0.002)
    dx_min = check_positive(dx_min, "dx_min", where=where)
    lo = np.zeros(dim) if lo is None else np.asarray(lo, np.float64).reshape(dim)
    w = graded_widths(n_side, dx_min, ratio)
    centres = np.cumsum(w) - 0.5 * w
    grid = np.meshgrid(*[lo[a] + centres for a in range(dim)], indexing="ij")
    position = np.stack([g.ravel() for g in grid], axis=1)
    logw = np.log(w)
    logsum = sum(np.meshgrid(*[logw] * dim, indexing="ij"))
    spacing = np.exp(logsum.ravel() / dim)
    return GradedSet(position, spacing)
