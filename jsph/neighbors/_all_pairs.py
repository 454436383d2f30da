"""All-pair O(N^2) search: every j is a candidate of every i (the exact reference).

Rows are processed in blocks (see ``AbstractNeighborSearch``), so 20k particles need
~ N * block * 4 bytes at a time, not N^2.
"""

from __future__ import annotations

import jax.numpy as jnp

from ._base import AbstractCandidateSearch
from ._improved_linked_list import _check_common


class AllPairs(AbstractCandidateSearch):
    """O(N^2) reference: every particle is a candidate of every particle."""

    def __init__(self, box, *, kappa: float = 2.0, skin: float = 0.0, pair_h: str = "mean"):
        _check_common(kappa, skin, pair_h)
        self.box, self.kappa, self.skin, self.pair_h = box, float(kappa), float(skin), pair_h

    def _initial_capacity(self, position, h):
        return ()

    def _grow(self, capacity, overflow, position, h, info):
        return capacity

    def _prepare(self, position, h, capacity):
        return (), jnp.int32(0)

    def _candidates(self, aux, position, h, rows, capacity):
        n = position.shape[0]
        return jnp.broadcast_to(jnp.arange(n, dtype=jnp.int32), (rows.shape[0], n))
