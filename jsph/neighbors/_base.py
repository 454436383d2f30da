"""Abstract neighbour search: ``allocate`` on the host, ``build``/``update`` inside jit.

Pair criterion (all methods): keep i != j when r_ij < kappa * h_ij + skin, with
h_ij = (h_i + h_j)/2 (Shi et al. 2017, eq. 1) or max(h_i, h_j) when the kernel-averaged
W_ij = (W(r, h_i) + W(r, h_j))/2 is used (its support is kappa * max(h_i, h_j)).
The skin makes the list a Verlet list: ``update`` rebuilds only when
2 max|x - x_ref| + kappa max(h - h_ref, 0) > skin, which guarantees that no pair inside the
true cut-off is missing in between.

Concrete methods implement ``_prepare`` (sorting / tree build for the whole set, jittable) and
``_candidates`` (candidate j's for a block of rows, a superset of the true neighbours); the base
class filters candidates by distance and compacts them into the [N, K] format, in row blocks so
that memory stays bounded for 10^6 particles.
"""

from __future__ import annotations

import abc
import math

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from ..space import Box
from ._list import OVERFLOW_NEIGHBORS, NeighborList

#: elements (rows x candidates) processed per block when filtering candidates
_BLOCK_BUDGET = 1 << 21


class AbstractNeighborSearch(eqx.Module):
    box: Box
    kappa: float = eqx.field(static=True)
    skin: float = eqx.field(static=True)
    pair_h: str = eqx.field(static=True)  # "mean" or "max"

    # ---- method-specific -------------------------------------------------------------------
    @abc.abstractmethod
    def _initial_capacity(self, position: np.ndarray, h: np.ndarray) -> tuple:
        """Host: method-specific capacities (hashable) measured from the data, with slack."""

    @abc.abstractmethod
    def _grow(self, capacity: tuple, overflow: int, position: np.ndarray, h: np.ndarray) -> tuple:
        """Host: larger capacities for the overflow bits set (neighbour capacity K excluded)."""

    @abc.abstractmethod
    def _prepare(self, position, h, capacity):
        """Jittable: (aux pytree, overflow bits) for the whole particle set."""

    @abc.abstractmethod
    def _candidates(self, aux, position, h, rows, capacity):
        """Jittable: candidate indices [B, M] for ``rows`` [B] (pad >= N); superset of neighbours."""

    # ---- shared machinery ----------------------------------------------------------------
    def cutoff(self, hi, hj):
        """Pair cut-off kappa * h_ij (without skin)."""
        hij = 0.5 * (hi + hj) if self.pair_h == "mean" else jnp.maximum(hi, hj)
        return self.kappa * hij

    def allocate(self, position, h, *, slack: float = 1.25, max_neighbors: int | None = None) -> NeighborList:
        """Host: size the capacities from the data, build, and grow until nothing overflows."""
        position = jnp.asarray(position)
        h = jnp.broadcast_to(jnp.asarray(h, position.dtype), position.shape[:1])
        pos_np, h_np = np.asarray(position), np.asarray(h)
        self._check_inputs(pos_np, h_np)
        capacity = self._initial_capacity(pos_np, h_np)
        k = max_neighbors or 8
        while True:
            nbrs = self._build(position, h, capacity, k)
            counts = np.asarray(_row_counts(nbrs))
            code = int(nbrs.overflow)
            if code == 0:
                if max_neighbors is None and counts.size:
                    k_wanted = max(8, int(math.ceil(counts.max() * slack)))
                    if k_wanted != k:  # resize K to the measured maximum with slack
                        return self._build(position, h, capacity, k_wanted)
                return nbrs
            if code & OVERFLOW_NEIGHBORS:
                k = max(2 * k, 8)
            if code & ~OVERFLOW_NEIGHBORS:
                capacity = self._grow(capacity, code, pos_np, h_np)

    def reallocate(self, position, h, nbrs: NeighborList, *, slack: float = 1.5) -> NeighborList:
        """Host: grow whatever overflowed in ``nbrs`` and rebuild (used by the run loop)."""
        code = int(nbrs.overflow)
        pos_np, h_np = np.asarray(position), np.asarray(h)
        capacity = nbrs.capacity
        k = nbrs.max_neighbors
        while True:
            if code & OVERFLOW_NEIGHBORS:
                k = int(math.ceil(k * slack)) + 1
            if code & ~OVERFLOW_NEIGHBORS:
                capacity = self._grow(capacity, code, pos_np, h_np)
            new = self._build(jnp.asarray(position), jnp.asarray(h), capacity, k)
            code = int(new.overflow)
            if code == 0:
                return new

    def build(self, position, h, nbrs: NeighborList) -> NeighborList:
        """Jittable full rebuild with the capacities of ``nbrs`` (overflow bits are sticky)."""
        new = self._build(position, h, nbrs.capacity, nbrs.max_neighbors)
        return eqx.tree_at(lambda n: (n.overflow, n.n_builds), new,
                           (new.overflow | nbrs.overflow, nbrs.n_builds + 1))

    def needs_rebuild(self, position, h, nbrs: NeighborList):
        """Jittable bool: has any particle moved (or h grown) enough to use up the skin?"""
        d = self.box.displacement(position, nbrs.reference_position)
        max_disp = jnp.sqrt(jnp.max(jnp.sum(d * d, axis=-1), initial=0.0))
        dh = jnp.max(jnp.maximum(h - nbrs.reference_h, 0.0), initial=0.0)
        return 2.0 * max_disp + self.kappa * dh > self.skin

    def update(self, position, h, nbrs: NeighborList) -> NeighborList:
        """Jittable: rebuild only when the Verlet skin is used up (always when skin == 0)."""
        if self.skin == 0.0:
            return self.build(position, h, nbrs)
        return jax.lax.cond(self.needs_rebuild(position, h, nbrs),
                            lambda: self.build(position, h, nbrs), lambda: nbrs)

    def _check_inputs(self, position: np.ndarray, h: np.ndarray):
        if position.ndim != 2 or position.shape[1] != self.box.dim:
            raise ValueError(f"position: expected shape [N, {self.box.dim}], got {position.shape}")
        if not np.all(np.isfinite(position)):
            raise ValueError("position: contains NaN or inf")
        if h.size and (not np.all(np.isfinite(h)) or np.any(h <= 0)):
            raise ValueError(f"h: must be finite and > 0, got range [{h.min()}, {h.max()}]")

    def _build(self, position, h, capacity, k: int) -> NeighborList:
        return _build_jit(self, position, h, capacity, k)

    def _block_rows(self, capacity, n: int, m: int) -> int:
        return int(max(1, min(n, _BLOCK_BUDGET // max(m, 1))))


def _row_counts(nbrs: NeighborList):
    return jnp.sum(nbrs.mask, axis=1)


@eqx.filter_jit
def _build_jit(search: AbstractNeighborSearch, position, h, capacity, k):
    return build_neighbor_list(search, position, h, capacity, k)


def build_neighbor_list(search: AbstractNeighborSearch, position, h, capacity, k: int) -> NeighborList:
    """Jittable: prepare, then filter candidates block by block and compact them to [N, K]."""
    n = position.shape[0]
    aux, overflow = search._prepare(position, h, capacity)
    if n == 0:
        idx = jnp.zeros((0, k), jnp.int32)
        return NeighborList(idx, position, h, jnp.asarray(overflow, jnp.int32), jnp.int32(1), capacity)
    # pad the state with one far-away dummy so that index n is safe to gather
    pos_pad = jnp.concatenate([position, jnp.zeros_like(position[:1])], axis=0)
    h_pad = jnp.concatenate([h, jnp.zeros_like(h[:1])], axis=0)
    m = search._candidates(aux, position, h, jnp.zeros((1,), jnp.int32), capacity).shape[1]
    b = search._block_rows(capacity, n, m)
    n_blocks = -(-n // b)
    rows_all = jnp.arange(n_blocks * b, dtype=jnp.int32).reshape(n_blocks, b)

    def one_block(rows):
        valid_row = rows < n
        rows_c = jnp.minimum(rows, n - 1)
        cand = search._candidates(aux, position, h, rows_c, capacity)  # [b, m]
        cand = jnp.where(cand >= n, n, cand)
        xi = position[rows_c][:, None, :]
        xj = pos_pad[cand]
        d = search.box.displacement(xi, xj)
        r2 = jnp.sum(d * d, axis=-1)
        cut = search.cutoff(h[rows_c][:, None], h_pad[cand]) + search.skin
        keep = (cand < n) & (cand != rows_c[:, None]) & (r2 < cut * cut) & valid_row[:, None]
        count = jnp.sum(keep, axis=1)
        slot = jnp.where(keep, jnp.cumsum(keep, axis=1) - 1, k)
        out = jnp.full((b, k + 1), n, jnp.int32)
        out = out.at[jnp.arange(b)[:, None], jnp.minimum(slot, k)].set(cand.astype(jnp.int32))
        return out[:, :k], jnp.max(count, initial=0)

    idx_blocks, max_count = jax.lax.map(one_block, rows_all)
    idx = idx_blocks.reshape(n_blocks * b, k)[:n]
    overflow = jnp.asarray(overflow, jnp.int32) | jnp.where(jnp.max(max_count) > k, OVERFLOW_NEIGHBORS, 0)
    return NeighborList(idx=idx, reference_position=position, reference_h=h,
                        overflow=overflow.astype(jnp.int32), n_builds=jnp.int32(1), capacity=capacity)
