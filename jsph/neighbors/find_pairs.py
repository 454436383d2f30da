"""``find_pairs``: every unordered neighbour pair of a point set, by any search method (host helper).

For users and tests: ``i, j = find_pairs(x, h, method="adt")`` returns the pairs i < j with
|x_i - x_j| < kappa (h_i + h_j) / 2, in a non-periodic box fitted around the points. The
search is sized and reallocated here; to limit recompilation across calls of different sizes,
the point set is padded with far-away dummy points up to a few bucket sizes (the dummies are
placed on a line beyond the bounding box, further apart than any cut-off, and never reported).
"""

from __future__ import annotations

import math

import numpy as np

from ..space import Box
from . import METHODS
from ._cell_grid import grid_spec, max_cell_occupancy

#: point counts are padded up to the next bucket: 2^k or 1.5 * 2^k (k >= 4)
_MIN_BUCKET = 16


def bucket_size(n: int) -> int:
    """Smallest 2^k or 3 * 2^(k-1) >= n (at least 16)."""
    if n <= _MIN_BUCKET:
        return _MIN_BUCKET
    k = int(math.ceil(math.log2(n)))
    mid = 3 * 2 ** (k - 2)
    return mid if mid >= n else 2**k


def find_pairs(positions, h, *, method: str, kappa: float = 2.0, pad: bool = True, **search_kwargs):
    """All unordered pairs (i, j), i < j, with |x_i - x_j| < kappa (h_i + h_j) / 2.

    positions [N, d] (d = 1..3), h scalar or [N] (> 0). ``method`` names a search in ``METHODS``
    (all_pairs, linked_list, improved_linked_list, adt); ``search_kwargs`` go to its constructor
    (e.g. ``allow_variable_h=True, h_const=...`` for linked_list). The box is the bounding box of
    the points, padded, non-periodic. ``pad`` pads N to a bucket size (fewer compilations).

    Returns (i, j): int64 NumPy arrays of equal length, sorted by (i, j).
    """
    from ..checks import check_find_pairs_inputs

    x, h, kappa = check_find_pairs_inputs(positions, h, kappa, method, METHODS)  # one-line errors
    n, d = x.shape
    if n == 0:
        return np.zeros(0, np.int64), np.zeros(0, np.int64)
    reach = kappa * float(h.max())
    if method == "linked_list" and search_kwargs.get("h_const") is not None:
        reach = max(reach, kappa * float(search_kwargs["h_const"]))
    lo, hi = x.min(axis=0), x.max(axis=0)
    grid = method in ("linked_list", "improved_linked_list")
    m = n
    if pad and not grid and bucket_size(n) > n:
        # (the cell lists compile per grid anyway; for the others a canonical box and a bucketed N
        # let repeated calls reuse the compiled search)
        m = bucket_size(n)
        x, h = _pad_far(x, h, m - n, lo, hi, reach)
    capacity = None
    if grid:
        # cell edge rounded up to a quarter octave and the box snapped to whole cells (a multiple
        # of 4 per axis): similar point sets then share one grid, i.e. one compilation
        cell = 2.0 ** (math.ceil(4 * math.log2(reach)) / 4)
        lo_s = np.floor(lo / cell) * cell - cell
        ncell = np.ceil((hi - lo_s) / cell) + 1
        ncell = np.ceil(ncell / 4) * 4
        box = Box(lo_s, lo_s + ncell * cell)
        shape, edge = grid_spec(box, cell)
        occ = max_cell_occupancy(box, x, shape, edge)
        cap = max(4, int(math.ceil(1.25 * occ)) + 1)
        capacity = (min(32, -(-cap // 4) * 4) if occ <= 32 else cap, cell)
    else:  # non-periodic: all_pairs and adt never look at the bounds
        box = Box([-1.0] * d, [1.0] * d)
    search = METHODS[method](box, kappa=kappa, **search_kwargs)
    nbrs = search.allocate(x, h, k_multiple=8, fit=False, _capacity=capacity)
    idx = np.asarray(nbrs.dense())
    rows = np.repeat(np.arange(m), idx.shape[1])
    cols = idx.ravel()
    keep = (cols < n) & (rows < n) & (rows < cols)
    i, j = rows[keep].astype(np.int64), cols[keep].astype(np.int64)
    order = np.lexsort((j, i))
    return i[order], j[order]


def _pad_far(x, h, count, lo, hi, reach):
    """Append ``count`` dummy points on a lattice of spacing 2 reach beyond the bounding box
    (along axis 0), with the smallest h: no pair involves a dummy."""
    n, d = x.shape
    side = int(math.ceil(count ** (1.0 / d)))
    grid = np.stack(np.meshgrid(*[np.arange(side)] * d, indexing="ij"), axis=-1).reshape(-1, d)[:count]
    dummy = lo + 2.0 * reach * grid
    dummy[:, 0] += (hi[0] - lo[0]) + 2.0 * reach
    return (np.concatenate([x, dummy.astype(x.dtype)]),
            np.concatenate([h, np.full(count, h.min(), h.dtype)]))
