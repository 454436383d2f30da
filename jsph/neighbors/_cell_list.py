"""Cell lists on a uniform grid: the shared machinery of ``LinkedList`` and ``ImprovedLinkedList``.

Particles are binned into cells of edge >= the largest cut-off, so that every neighbour of a
particle lies in the 3^d cells around its own. Two paths, chosen by the cell capacity C (the
most particles one cell may hold, a static capacity):

* C <= 32 (uniform h, or mildly graded sets): cells are *blocks* of C slots; the particles are
  sorted by cell id (``_bits.radix_argsort``: one or two packed uint32 sorts) and every cell tests
  its 3^d neighbour cells block against block (``_blocks``).
* C > 32 (strongly graded sets with cell = kappa h_max: the fine region crowds into few cells):
  the generic per-particle candidate filter of ``AbstractCandidateSearch`` (candidates: the
  3^d * C slots around the particle's cell). Its cost grows with C, i.e. with the square of the
  stretching ratio in 2D; that is the behaviour the seed measures and the ADT removes.

Overflow: a cell holding more than C particles sets OVERFLOW_CELL; a cut-off longer than the cell
edge (h grew) sets OVERFLOW_CELL_SIZE; the host grows C or the cell.
"""

from __future__ import annotations

import abc
import math

import jax.numpy as jnp
import numpy as np

from ._base import AbstractCandidateSearch
from ._bits import prefix_sum, radix_argsort
from ._blocks import block_compact, block_counts, block_tables, block_words
from ._cell_grid import (
    cell_coords,
    cell_offsets,
    gather_candidates,
    grid_spec,
    linear_id,
    max_cell_occupancy,
    sort_into_cells,
)
from ._host_counts import uniform_h_counts
from ._list import OVERFLOW_CELL, OVERFLOW_CELL_SIZE

#: largest cell capacity served by the block path (one 32-bit word per particle and cell)
BLOCK_CAPACITY = 32


class AbstractCellList(AbstractCandidateSearch):
    """Cell list, capacity = (cell_capacity, cell_size)."""

    @abc.abstractmethod
    def _cell_size_for(self, h: np.ndarray) -> float:
        """Host: the cell edge needed for smoothing lengths h (largest cut-off + skin)."""

    def _max_cut(self, h):
        """Jittable: the largest pair cut-off + skin (compared with the cell edge)."""
        return self.kappa * jnp.max(h, initial=0.0) + self.skin

    def _extra_bits(self, h):
        return jnp.int32(0)

    # ---- capacities ------------------------------------------------------------------------
    def _initial_capacity(self, position, h):
        cell_size = self._cell_size_for(h)
        shape, edge = grid_spec(self.box, cell_size)
        occ = max_cell_occupancy(self.box, position, shape, edge)
        return self._checked((self._with_slack(occ), cell_size), shape)

    def _host_counts(self, position, h):
        """The counts for one h on the host (the cell edge and occupancy are measured here already)."""
        return uniform_h_counts(self.box, position, h, self.kappa, self.skin)

    def _checked(self, capacity, shape):
        """The grid spans the whole box: refuse grids whose slot table would not fit int32."""
        n_cells = int(np.prod(shape))
        if n_cells * min(capacity[0], BLOCK_CAPACITY) >= 2**31 - 1 or n_cells >= 2**28:
            raise ValueError(f"box: a cell grid of {shape} cells (edge {capacity[1]:.4g}) over the box "
                             f"{self.box.lo}..{self.box.hi} is too large; use a box that fits the particles "
                             "or method 'adt'")
        return capacity

    @staticmethod
    def _with_slack(occ: int) -> int:
        cap = max(4, int(math.ceil(occ * 1.25)) + 1)
        # stay on the fast block path when the measured occupancy allows it
        return BLOCK_CAPACITY if occ <= BLOCK_CAPACITY < cap else cap

    def _grow(self, capacity, overflow, position, h, info):
        cell_capacity, cell_size = capacity
        if overflow & OVERFLOW_CELL_SIZE:
            cell_size = max(cell_size * 1.1, self._cell_size_for(h))
        shape, edge = grid_spec(self.box, cell_size)
        occ = max_cell_occupancy(self.box, position, shape, edge)
        if overflow & (OVERFLOW_CELL | OVERFLOW_CELL_SIZE):
            cell_capacity = max(int(math.ceil(cell_capacity * 1.5)), self._with_slack(occ))
        return self._checked((cell_capacity, cell_size), shape)

    def _grid(self, capacity):
        shape, edge = grid_spec(self.box, capacity[1])
        return shape, edge, cell_offsets(self.box, shape)

    # ---- stage 1 / stage 2 dispatch --------------------------------------------------------
    def _pairs(self, position, h, capacity):
        if capacity[0] > BLOCK_CAPACITY:
            data, counts, overflow, info = super()._pairs(position, h, capacity)
            return data, counts, overflow | self._extra_bits(h), info
        return self._block_pairs(position, h, capacity)

    def _compact(self, data, position, h, capacity, k):
        if capacity[0] > BLOCK_CAPACITY:
            return super()._compact(data, position, h, capacity, k)
        words, nbr, bid, slot_of, placed = data
        return block_compact(words, nbr, bid, slot_of, capacity[0], k, order=placed)

    # ---- block path ------------------------------------------------------------------------
    def _block_pairs(self, position, h, capacity):
        cap = capacity[0]
        n = position.shape[0]
        shape, edge, offsets = self._grid(capacity)
        n_cells = int(np.prod(shape))
        if n == 0:
            empty = jnp.zeros((0,), jnp.int32)
            data = (jnp.zeros((0, 1), jnp.uint32), jnp.zeros((1, 1), jnp.int32),
                    jnp.zeros((1, 8), jnp.int32), empty, empty)
            return data, empty, jnp.int32(0), ()
        x = self.box.wrap(position)
        cid = linear_id(cell_coords(self.box, x, shape, edge), shape)
        order = radix_argsort(cid, n_cells)
        sorted_cid = cid[order]
        counts = jnp.zeros((n_cells,), jnp.int32).at[cid].add(1)
        start = prefix_sum(counts) - counts
        rank = jnp.arange(n, dtype=jnp.int32) - start[sorted_cid]
        ok = rank < cap
        slot = sorted_cid * cap + jnp.minimum(rank, cap - 1)
        ids = jnp.full((n_cells * cap,), n, jnp.int32).at[jnp.where(ok, slot, n_cells * cap)].set(
            order, mode="drop")
        slot_of = jnp.zeros((n,), jnp.int32).at[order].set(slot, unique_indices=True)
        bx, bh, bid = block_tables(x, h, ids.reshape(n_cells, cap), n)
        nbr = _stencil(self.box, shape, offsets)
        words = block_words(self, bx, bh, bid, nbr, cap, n)
        overflow = jnp.where(jnp.max(counts) > cap, OVERFLOW_CELL, 0)
        overflow |= jnp.where(self._max_cut(h) > min(edge), OVERFLOW_CELL_SIZE, 0)
        overflow = overflow.astype(jnp.int32) | self._periodic_bits(h) | self._extra_bits(h)
        placed = jnp.where(ok, order, n)  # particles in cell order (N: not placed, cell full)
        return (words, nbr, bid, slot_of, placed), block_counts(words, slot_of), overflow, ()

    # ---- generic path (AbstractCandidateSearch) ------------------------------------------
    def _prepare(self, position, h, capacity):
        shape, edge, _ = self._grid(capacity)
        x = self.box.wrap(position)
        order, start, count, coords, overflow = sort_into_cells(
            self.box, x, h, capacity[0], shape, edge, self._max_cut(h))
        return (order, start, count, coords), overflow

    def _candidates(self, aux, position, h, rows, capacity):
        order, start, count, coords = aux
        shape, _, offsets = self._grid(capacity)
        return gather_candidates(self.box, order, start, count, coords[rows], shape, offsets, capacity[0])


def _stencil(box, shape, offsets):
    """[n_cells, n_offsets] linear ids of the cells around every cell (pad n_cells outside)."""
    n_cells = int(np.prod(shape))
    strides = np.cumprod((1,) + tuple(shape[:-1]))
    lin = jnp.arange(n_cells, dtype=jnp.int32)
    coords = jnp.stack([(lin // int(st)) % int(n) for st, n in zip(strides, shape)], axis=-1)
    nshape = jnp.asarray(shape, jnp.int32)
    nc = coords[:, None, :] + jnp.asarray(offsets)[None]
    inside = jnp.all(((nc >= 0) & (nc < nshape)) | jnp.asarray(box.periodic), axis=-1)
    cid = linear_id(jnp.mod(nc, nshape), shape)
    return jnp.where(inside, cid, n_cells).astype(jnp.int32)
