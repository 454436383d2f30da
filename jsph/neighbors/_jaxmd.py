"""A constant-h neighbour search backed by jax-md's cell list (optional: ``pip install 'jsph[jaxmd]'``).

It exists for comparison: the same padded [N, K] format as jsph's own searches (jax-md's Dense
neighbour list is indices [N, K] padded with N, without self, each pair in both rows), so the two
can be cross-checked pair for pair (``tests/test_neighbors_jaxmd.py``) and timed side by side
(``experiments/bench_nnps.py``). jsph's own lists handle variable h, which jax-md's fixed cut-off
cannot; the solver does not use this module.

    i, j = find_pairs_jaxmd(x, h, kappa=2.0)             # pairs i < j with |x_i - x_j| < kappa h
    search = JaxMDSearch(box_size, cutoff, periodic=False)
    nbrs = search.allocate(x); nbrs = search.update(x, nbrs)  # jittable update, overflow as data
    idx = search.idx(nbrs)                                 # [N, K] int32, pad N (jsph's format)
"""

from __future__ import annotations

import numpy as np


def _jax_md():
    try:
        from jax_md import partition, space
    except ImportError:  # the optional extra is not installed
        raise ImportError("jax-md is not installed: pip install 'jsph[jaxmd]' (it is only used for "
                          "comparison; jsph's own neighbour searches need nothing extra)") from None
    return partition, space


class JaxMDSearch:
    """jax-md Dense cell-list neighbour list for a fixed cut-off (host allocation, jittable update).

    box_size [d]: the domain [0, box_size) (positions must lie in it; ``find_pairs_jaxmd`` shifts
    them); cutoff: kappa * h; skin: Verlet skin (jax-md's ``dr_threshold``); periodic: wrap the box."""

    def __init__(self, box_size, cutoff: float, *, skin: float = 0.0, periodic: bool = False,
                 capacity_multiplier: float = 1.25):
        import jax.numpy as jnp

        partition, space = _jax_md()
        if not cutoff > 0:
            raise ValueError(f"cutoff: must be > 0, got {cutoff}")
        box = jnp.asarray(box_size, dtype=jnp.result_type(float))
        disp, _ = space.periodic(box) if periodic else space.free()
        # jax-md's cell list needs >= 3 cells per axis; smaller boxes fall back to all pairs
        use_cells = bool(np.all(np.asarray(box_size) >= 3 * (cutoff + skin)))
        self.cutoff, self.skin = float(cutoff), float(skin)
        self.fns = partition.neighbor_list(disp, box, cutoff, dr_threshold=skin,
                                           capacity_multiplier=capacity_multiplier,
                                           disable_cell_list=not use_cells, format=partition.Dense)

    def allocate(self, position):
        """Host: size K from the data and build (grows until nothing overflows)."""
        nbrs = self.fns.allocate(position)
        while bool(nbrs.did_buffer_overflow):
            nbrs = self.fns.allocate(position, extra_capacity=max(1, nbrs.idx.shape[1] // 4))
        return nbrs

    def update(self, position, nbrs):
        """Jittable update; ``nbrs.did_buffer_overflow`` flags a truncated list (reallocate on the host)."""
        return self.fns.update(position, nbrs)

    @staticmethod
    def idx(nbrs):
        """jsph's format: [N, K] int32 neighbour indices padded with N."""
        return nbrs.idx


def find_pairs_jaxmd(positions, h, *, kappa: float = 2.0):
    """All unordered pairs (i, j), i < j, with |x_i - x_j| < kappa h (one h for all points), by jax-md.

    Same contract as ``jsph.neighbors.find_pairs`` with a scalar h (non-periodic, box fitted
    around the points). Returns int64 NumPy arrays sorted by (i, j)."""
    x = np.asarray(positions, dtype=np.float64 if np.asarray(positions).dtype == np.float64 else np.float32)
    if x.ndim != 2 or not 1 <= x.shape[1] <= 3:
        raise ValueError(f"positions: expected shape [N, d] with d in 1..3, got {x.shape}")
    h_arr = np.asarray(h, dtype=x.dtype)
    if h_arr.ndim and not np.all(h_arr == h_arr.flat[0]):
        raise ValueError("h: jax-md's neighbour list has one cut-off; give a scalar h (jsph's own searches "
                         "handle variable h)")
    cutoff = float(kappa * h_arr.flat[0]) if h_arr.ndim else float(kappa * h_arr)
    n = x.shape[0]
    if n < 2:
        return np.zeros(0, np.int64), np.zeros(0, np.int64)
    lo = x.min(axis=0) - cutoff
    shifted = x - lo
    box = np.maximum(shifted.max(axis=0) + cutoff, 3.0 * cutoff)
    search = JaxMDSearch(box, cutoff)
    idx = np.asarray(search.idx(search.allocate(shifted)))
    rows = np.repeat(np.arange(n), idx.shape[1])
    cols = idx.ravel()
    keep = (cols < n) & (rows < cols)
    i, j = rows[keep].astype(np.int64), cols[keep].astype(np.int64)
    order = np.lexsort((j, i))
    return i[order], j[order]
