"""Improved linked list (Shi et al. 2017): cell edge = kappa h_max, pair kept when r < kappa h_ij.

The classic linked list sizes cells from a single h; with per-particle h the cell must cover
the largest interaction radius, kappa * h_max (+ skin), and pairs are accepted with the
symmetric h_ij = (h_i + h_j)/2. For strongly graded particle sets (large dx_max/dx_min) the
cells of the fine region hold many particles, so the cost grows with the stretching ratio;
that is the effect the balanced ADT (``adt``) removes.
"""

from __future__ import annotations

import math

import equinox as eqx
import jax.numpy as jnp
import numpy as np

from ._base import AbstractCandidateSearch
from ._cell_grid import cell_offsets, gather_candidates, grid_spec, max_cell_occupancy, sort_into_cells
from ._list import OVERFLOW_CELL, OVERFLOW_CELL_SIZE


class ImprovedLinkedList(AbstractCandidateSearch):
    """Cell list for variable h. capacity = (cell_capacity, cell_size)."""

    def __init__(self, box, *, kappa: float = 2.0, skin: float = 0.0, pair_h: str = "mean"):
        _check_common(kappa, skin, pair_h)
        self.box, self.kappa, self.skin, self.pair_h = box, float(kappa), float(skin), pair_h

    def _cell_size_for(self, h: np.ndarray) -> float:
        hmax = float(h.max()) if h.size else 1.0
        return self.kappa * hmax + self.skin

    def _initial_capacity(self, position, h):
        cell_size = self._cell_size_for(h)
        shape, edge = grid_spec(self.box, cell_size)
        occ = max_cell_occupancy(self.box, position, shape, edge)
        return (max(4, int(math.ceil(occ * 1.25)) + 1), cell_size)

    def _grow(self, capacity, overflow, position, h, info):
        cell_capacity, cell_size = capacity
        if overflow & OVERFLOW_CELL_SIZE:
            cell_size = max(cell_size * 1.1, self._cell_size_for(h))
        shape, edge = grid_spec(self.box, cell_size)
        occ = max_cell_occupancy(self.box, position, shape, edge)
        if overflow & OVERFLOW_CELL or overflow & OVERFLOW_CELL_SIZE:
            cell_capacity = max(int(math.ceil(cell_capacity * 1.5)), int(math.ceil(occ * 1.25)) + 1)
        return (cell_capacity, cell_size)

    def _grid(self, capacity):
        shape, edge = grid_spec(self.box, capacity[1])
        return shape, edge, cell_offsets(self.box, shape)

    def _prepare(self, position, h, capacity):
        shape, edge, _ = self._grid(capacity)
        max_cut = self.kappa * jnp.max(h, initial=0.0) + self.skin
        order, start, count, coords, overflow = sort_into_cells(
            self.box, position, h, capacity[0], shape, edge, max_cut)
        return (order, start, count, coords), overflow

    def _candidates(self, aux, position, h, rows, capacity):
        order, start, count, coords = aux
        shape, _, offsets = self._grid(capacity)
        return gather_candidates(self.box, order, start, count, coords[rows], shape, offsets, capacity[0])


def _check_common(kappa, skin, pair_h):
    if not (kappa > 0):
        raise ValueError(f"kappa: must be > 0, got {kappa}")
    if not (skin >= 0):
        raise ValueError(f"skin: must be >= 0, got {skin}")
    if pair_h not in ("mean", "max"):
        raise ValueError(f"pair_h: must be 'mean' or 'max', got {pair_h!r}")
