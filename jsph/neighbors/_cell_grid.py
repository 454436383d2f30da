"""A fixed-capacity uniform cell grid over the box (shared by the linked-list searches).

Particles are sorted by linear cell id (``_bits.radix_argsort``); each cell's slice of the sorted
order comes from a histogram and its prefix sum. A query visits the 3^d cells around a particle's cell and reads at
most ``cell_capacity`` particles per cell; more sets OVERFLOW_CELL. On open axes particles outside
the box are clamped into the edge cells, which keeps the search exact (the edge cell is at least
one cut-off wide); on periodic axes the cells tile the period exactly and wrap.
"""

from __future__ import annotations

import itertools
import math

import jax.numpy as jnp
import numpy as np

from ..space import Box
from ._bits import prefix_sum, radix_argsort
from ._list import OVERFLOW_CELL, OVERFLOW_CELL_SIZE


def grid_spec(box: Box, cell_size: float) -> tuple[tuple[int, ...], tuple[float, ...]]:
    """Host: (cells per axis, cell edge per axis) with every edge >= cell_size."""
    shape, edge = [], []
    for lo, hi, per in zip(box.lo, box.hi, box.periodic):
        length = hi - lo
        n = max(1, int(math.floor(length / cell_size))) if per else max(1, int(math.ceil(length / cell_size)))
        shape.append(n)
        edge.append(length / n if per else cell_size)
    return tuple(shape), tuple(edge)


def cell_offsets(box: Box, shape) -> np.ndarray:
    """[n_offsets, d] neighbour-cell offsets; on periodic axes with < 3 cells, no offset twice."""
    per_axis = []
    for n, per in zip(shape, box.periodic):
        per_axis.append((0,) if (per and n == 1) else (0, 1) if (per and n == 2) else (-1, 0, 1))
    return np.array(list(itertools.product(*per_axis)), dtype=np.int32)


def cell_coords(box: Box, position, shape, edge):
    """[N, d] integer cell coordinates (clamped on open axes, wrapped on periodic ones)."""
    lo = jnp.asarray(box.lo, position.dtype)
    c = jnp.floor((position - lo) / jnp.asarray(edge, position.dtype)).astype(jnp.int32)
    n = jnp.asarray(shape, jnp.int32)
    return jnp.where(jnp.asarray(box.periodic), jnp.mod(c, n), jnp.clip(c, 0, n - 1))


def linear_id(c, shape):
    strides = np.cumprod((1,) + tuple(shape[:-1])).astype(np.int32)
    return jnp.sum(c * jnp.asarray(strides), axis=-1, dtype=jnp.int32)


def sort_into_cells(box: Box, position, h, cell_capacity: int, shape, edge, max_cutoff):
    """Jittable: (order, start, count, coords, overflow) of the cell grid (order: particles by
    cell, via ``radix_argsort``; start/count per cell from a histogram)."""
    coords = cell_coords(box, position, shape, edge)
    cid = linear_id(coords, shape)
    n_cells = int(np.prod(shape))
    order = radix_argsort(cid, n_cells)
    count = jnp.zeros((n_cells,), jnp.int32).at[cid].add(1)
    start = prefix_sum(count) - count
    overflow = jnp.where(jnp.max(count, initial=0) > cell_capacity, OVERFLOW_CELL, 0)
    overflow |= jnp.where(max_cutoff > min(edge), OVERFLOW_CELL_SIZE, 0)
    return order, start, count, coords, overflow.astype(jnp.int32)


def gather_candidates(box: Box, order, start, count, coords_rows, shape, offsets, cell_capacity: int):
    """Candidates [B, n_offsets * cell_capacity] (pad = N) for rows with cell coords [B, d]."""
    n = order.shape[0]
    nshape = jnp.asarray(shape, jnp.int32)
    nc = coords_rows[:, None, :] + jnp.asarray(offsets)[None]  # [B, O, d]
    cid = linear_id(jnp.mod(nc, nshape), shape)  # [B, O]
    s = start[cid]
    c = count[cid]
    # open axes only: a cell beyond the grid is empty (periodic axes wrap). Testing the periodic
    # axes too (`| periodic`) gives XLA a constant [B, O] mask to fold at compile time.
    for a, per in enumerate(box.periodic):
        if not per:
            c = jnp.where((nc[..., a] >= 0) & (nc[..., a] < shape[a]), c, 0)
    k = jnp.arange(cell_capacity, dtype=jnp.int32)
    slot = s[..., None] + k  # [B, O, C]
    valid = k < c[..., None]
    cand = jnp.where(valid, order[jnp.minimum(slot, n - 1)], n)
    return cand.reshape(cand.shape[0], -1)


def max_cell_occupancy(box: Box, position: np.ndarray, shape, edge) -> int:
    """Host: the largest number of particles in one cell."""
    if position.shape[0] == 0:
        return 0
    coords = np.asarray(cell_coords(box, jnp.asarray(position), shape, edge))
    cid = np.asarray(linear_id(jnp.asarray(coords), shape))
    return int(np.bincount(cid).max())
