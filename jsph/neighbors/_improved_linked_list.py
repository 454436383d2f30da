"""Improved linked list (Shi et al. 2017): cell edge = kappa h_max, pair kept when r < kappa h_ij.

The classic linked list sizes cells from a single h; with per-particle h the cell must cover
the largest interaction radius, kappa * h_max (+ skin), and pairs are accepted with the
symmetric h_ij = (h_i + h_j)/2. For strongly graded particle sets (large dx_max/dx_min) the
cells of the fine region hold many particles, so the cost grows with the stretching ratio;
that is the effect the balanced ADT (``adt``) removes.
"""

from __future__ import annotations

from ._cell_list import AbstractCellList


class ImprovedLinkedList(AbstractCellList):
    """Cell list for variable h. capacity = (cell_capacity, cell_size)."""

    def __init__(self, box, *, kappa: float = 2.0, skin: float = 0.0, pair_h: str = "mean"):
        _check_common(kappa, skin, pair_h)
        self.box, self.kappa, self.skin, self.pair_h = box, float(kappa), float(skin), pair_h

    def _cell_size_for(self, h):
        hmax = float(h.max()) if h.size else 1.0
        return self.kappa * hmax + self.skin


def _check_common(kappa, skin, pair_h):
    if not (kappa > 0):
        raise ValueError(f"kappa: must be > 0, got {kappa}")
    if not (skin >= 0):
        raise ValueError(f"skin: must be >= 0, got {skin}")
    if pair_h not in ("mean", "max"):
        raise ValueError(f"pair_h: must be 'mean' or 'max', got {pair_h!r}")
