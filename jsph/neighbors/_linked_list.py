"""Classic linked list (cell list) for a constant smoothing length.

Cells of edge kappa h + skin; a pair is kept when r < kappa h + skin. It is exact only when every
particle has the same h, so it refuses non-constant h: ``allocate`` raises a ValueError, and
inside jit (``update`` with h that became non-constant) it sets the VARIABLE_H bit, which the
host turns into the same error. To *measure* what it misses on a variable-h set (Shi et al.
2017, slide "Methods--NNPS": the linked list "can't solve variable smoothing length problems"),
opt in with ``allow_variable_h=True, h_const=H``: cells and the cut-off then use H for every
particle, whatever h is passed.
"""

from __future__ import annotations

import equinox as eqx
import jax.numpy as jnp

from ._cell_list import AbstractCellList
from ._improved_linked_list import _check_common
from ._list import VARIABLE_H

#: relative spread (h_max - h_min) / h_max up to which h counts as constant
H_RTOL = 1e-6


class LinkedList(AbstractCellList):
    """Cell list for constant h. capacity = (cell_capacity, cell_size).

    allow_variable_h, h_const: opt-in to run with a non-constant h anyway, using ``h_const`` for
    the cells and the cut-off (kappa h_const + skin) of every pair; pairs of the true criterion
    r < kappa h_ij that this misses are the point of the exercise.
    """

    allow_variable_h: bool = eqx.field(static=True)
    h_const: float | None = eqx.field(static=True)

    def __init__(self, box, *, kappa: float = 2.0, skin: float = 0.0, pair_h: str = "mean",
                 allow_variable_h: bool = False, h_const: float | None = None):
        _check_common(kappa, skin, pair_h)
        if allow_variable_h and (h_const is None or not float(h_const) > 0):
            raise ValueError("h_const: allow_variable_h=True needs h_const > 0, the smoothing length used "
                             f"for every particle (got {h_const!r})")
        if h_const is not None and not allow_variable_h:
            raise ValueError("h_const: only used with allow_variable_h=True")
        self.box, self.kappa, self.skin, self.pair_h = box, float(kappa), float(skin), pair_h
        self.allow_variable_h = bool(allow_variable_h)
        self.h_const = None if h_const is None else float(h_const)

    def _check_host(self, position, h):
        if self.allow_variable_h or h.size == 0:
            return
        lo, hi = float(h.min()), float(h.max())
        if hi - lo > H_RTOL * hi:
            raise ValueError(
                f"h: linked_list needs a constant smoothing length, got h in [{lo:.6g}, {hi:.6g}] "
                f"(ratio {hi / lo:.4g}); use method 'improved_linked_list' or 'adt' for variable h, or "
                "LinkedList(..., allow_variable_h=True, h_const=H) to run with one h and count the "
                "pairs it misses")

    def _cell_size_for(self, h):
        if self.h_const is not None:
            return self.kappa * self.h_const + self.skin
        return self.kappa * (float(h.max()) if h.size else 1.0) + self.skin

    def _max_cut(self, h):
        if self.h_const is not None:
            return jnp.asarray(self.kappa * self.h_const + self.skin, h.dtype)
        return super()._max_cut(h)

    def _extra_bits(self, h):
        if self.allow_variable_h or h.shape[0] == 0:
            return jnp.int32(0)
        spread = jnp.max(h) - jnp.min(h)
        return jnp.where(spread > H_RTOL * jnp.max(h), VARIABLE_H, 0).astype(jnp.int32)

    def cutoff(self, hi, hj):
        """kappa h_ij, or kappa h_const for every pair when running with the opt-in."""
        if self.h_const is None:
            return super().cutoff(hi, hj)
        shape = jnp.broadcast_shapes(jnp.shape(hi), jnp.shape(hj))
        return jnp.full(shape, self.kappa * self.h_const, jnp.result_type(hi, hj))
