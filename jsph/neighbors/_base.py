"""Abstract neighbour search: ``allocate`` on the host, ``build``/``update`` inside jit.

Pair criterion (all methods): keep i != j when r_ij < kappa * h_ij + skin, with
h_ij = (h_i + h_j)/2 (Shi et al. 2017, eq. 1) or max(h_i, h_j) when the kernel-averaged
W_ij = (W(r, h_i) + W(r, h_j))/2 is used (its support is kappa * max(h_i, h_j)).
The skin makes the list a Verlet list: ``update`` rebuilds only when
2 max|x - x_ref| + kappa max(h - h_ref, 0) > skin, which guarantees that no pair inside the
true cut-off is missing in between.

A build has two jittable stages, so that the host can size K without recompiling the search:

* ``_pairs(position, h, capacity) -> (data, counts [N], overflow, info)``: the method's work
  (sorting, tree, candidate tests); ``counts`` are the exact neighbour counts, ``overflow`` the
  method's capacity bits, ``info`` a tuple of int32 scalars the host uses to size capacities;
* ``_compact(data, k) -> idx [N, K]``: the padded neighbour matrix.

``allocate`` runs stage 1 (one compilation per capacity), reads the counts and sizes K, then runs
stage 2 (a small graph). ``build``/``update`` fuse both inside the caller's jit.

``AbstractCandidateSearch`` is the generic implementation for methods that can list a superset
of candidates per particle (all-pair, cell lists with large cells): candidates are filtered by
distance block by block so that memory stays bounded.
"""

from __future__ import annotations

import abc
import math

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from ..space import Box
from ._bits import compact_rows
from ._list import (OVERFLOW_CELL_SIZE, OVERFLOW_NEIGHBORS, OVERFLOW_TAIL, VARIABLE_H, NeighborList,
                    describe_overflow)
from ._tiers import TAIL_GROWTH, grow_rows, grow_tiers, plan_tiers, split_tiers

#: elements (rows x candidates) processed per block when filtering candidates
_BLOCK_BUDGET = 1 << 21
#: ``reallocate_from_run`` also grows a capacity whose measured need is above this fraction of it
NEAR_FULL = 0.8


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
    def _grow(self, capacity: tuple, overflow: int, position: np.ndarray, h: np.ndarray, info: tuple) -> tuple:
        """Host: larger capacities for the overflow bits set (neighbour capacity K excluded)."""

    @abc.abstractmethod
    def _pairs(self, position, h, capacity):
        """Jittable stage 1: (data pytree, counts [N] int32, overflow int32, info tuple of int32)."""

    @abc.abstractmethod
    def _compact(self, data, position, h, capacity, k: int):
        """Jittable stage 2: neighbour matrix idx [N, k] int32 (pad N) from stage 1's data."""

    def _fit(self, capacity: tuple, info: tuple, slack: float) -> tuple:
        """Host: capacities trimmed to what stage 1 measured (``info``), with ``slack``."""
        return capacity

    def _check_host(self, position: np.ndarray, h: np.ndarray):
        """Host: method-specific input checks (raise ValueError)."""

    def _host_counts(self, position: np.ndarray, h: np.ndarray) -> np.ndarray | None:
        """Host: the exact neighbour counts [N] (never below the device build's) where the method's capacities
        need no device run to be known (``allocate(built=False)`` then compiles no search); default None."""
        return None

    # ---- shared machinery ----------------------------------------------------------------
    def cutoff(self, hi, hj):
        """Pair cut-off kappa * h_ij (without skin)."""
        hij = 0.5 * (hi + hj) if self.pair_h == "mean" else jnp.maximum(hi, hj)
        return self.kappa * hij

    def allocate(self, position, h, *, slack: float = 1.25, max_neighbors: int | None = None,
                 k_multiple: int = 1, fit: bool = True, tiers: int = 1, built: bool = True,
                 _capacity: tuple | None = None) -> NeighborList:
        """Host: size the capacities from the data, build, and grow until nothing overflows.

        K = ceil(slack * max neighbour count), rounded up to a multiple of ``k_multiple`` (fewer
        distinct shapes, fewer compilations), unless ``max_neighbors`` is given; the method's own
        capacities are trimmed to the measured need (``_fit``) unless ``fit`` is False (then they
        only grow from the initial guess: one compilation less). ``tiers=2``: split K into the two
        tiers of ``_tiers.plan_tiers`` where that saves slot work (the run paths do; 1: one [N, K]).
        ``built=False``: the capacities only, as a stale list (no entries, rebuilt by the first ``build`` or
        ``update``) for a caller that rebuilds it at once (the run's start state does): stage 2 is then not
        compiled on the host (~1 s at the default dam break); the overflow bits are those of the counts.
        Methods whose capacities are host-measured count on the host too (``_host_counts``: the cell lists
        for one h), so that no device search is compiled here at all; the caller checks its build's bits.
        """
        position, h, pos_np, h_np = self._host_inputs(position, h)
        capacity = self._initial_capacity(pos_np, h_np) if _capacity is None else _capacity
        counts = self._host_counts(pos_np, h_np) if not built and _capacity is None else None
        if counts is None:
            capacity, data, counts = self._stage1_until_fits(position, h, pos_np, h_np, capacity, slack, fit=fit)
        c_max = int(np.max(counts, initial=0))
        k = max_neighbors or max(1, int(math.ceil(c_max * slack)))
        if max_neighbors is None and k_multiple > 1:
            k = -(-k // k_multiple) * k_multiple
        tiers = plan_tiers(counts, k, tiers)
        if not built:
            k1, m, k2 = tiers
            need = _host_need(counts, c_max, k1, m)
            stale = self._stale(position, h, None, capacity, tiers, need=need)
            bits = (OVERFLOW_NEIGHBORS if c_max > k1 + k2 else 0) | (OVERFLOW_TAIL if need[1] > m > 0 else 0)
            return eqx.tree_at(lambda nb: nb.overflow, stale, jnp.int32(bits))
        return self._stage2(data, counts, position, h, capacity, tiers, c_max)

    def reallocate(self, position, h, nbrs: NeighborList, *, slack: float = 1.25) -> NeighborList:
        """Host: grow whatever overflowed in ``nbrs`` and rebuild (used by the run loop)."""
        position, h, pos_np, h_np = self._host_inputs(position, h)
        code = int(nbrs.overflow)
        if code & VARIABLE_H:
            self._check_host(pos_np, h_np)  # raises with the method's explanation
        capacity = nbrs.capacity
        if code & ~(OVERFLOW_NEIGHBORS | OVERFLOW_TAIL):
            capacity = self._grow(capacity, code, pos_np, h_np, ())
        capacity, data, counts = self._stage1_until_fits(position, h, pos_np, h_np, capacity, slack, fit=False)
        c_max = int(np.max(counts, initial=0))
        k = nbrs.max_neighbors
        if code & OVERFLOW_NEIGHBORS or c_max > k:
            k = _grown_width(k, c_max, bool(nbrs.tiers[1]), slack)
        k1, m, _ = tiers = grow_tiers(counts, nbrs.tiers, k, bool(code & OVERFLOW_TAIL))
        while m < len(counts) and int(np.sum(counts > k1)) > m:  # the state to rebuild from must fit
            k1, m, _ = tiers = grow_tiers(counts, tiers, k, True)
        return self._stage2(data, counts, position, h, capacity, tiers, c_max)

    def reallocate_from_run(self, position, h, nbrs: NeighborList, *, slack: float = 1.25) -> NeighborList:
        """Host: grow what overflowed in a run from what its builds measured (``nbrs.need``), without running
        or compiling the search on the host; for a caller that reruns from the state ``position``, ``h``.

        ``reallocate`` measures the counts again at that state (the start of the rerun, before the overflow:
        an underestimate) with stage 1 compiled for the new capacities (2-5 s per reallocation, beside the
        step's own recompile); here K and the tail's rows come from the counts of the overflowing build itself.
        Capacities at least 80 % used by what was measured grow too (one compile instead of two in a row).
        The list returned has the new shapes but no entries: it is stale (``reference_h`` = -inf), so the
        first ``update`` rebuilds it (the step rebuilds before it evaluates). Never evaluate with it unbuilt.
        """
        position, h, pos_np, h_np = self._host_inputs(position, h)
        code = int(nbrs.overflow)
        if code & VARIABLE_H:
            self._check_host(pos_np, h_np)  # raises with the method's explanation
        c_max, rows_over, method_need = (int(v) for v in np.asarray(nbrs.need))
        capacity = nbrs.capacity
        if code & ~(OVERFLOW_NEIGHBORS | OVERFLOW_TAIL):
            capacity = self._grow(capacity, code, pos_np, h_np, ())
        capacity = self._grow_to_need(capacity, method_need, pos_np.shape[0])
        k = nbrs.max_neighbors
        k1, m, _ = nbrs.tiers
        if code & OVERFLOW_NEIGHBORS or c_max > NEAR_FULL * k:
            k = _grown_width(k, c_max, bool(m), slack)
        tiers = (k, 0, 0) if m == 0 else (min(k1, k - 1), m, k - min(k1, k - 1))
        if m and (code & OVERFLOW_TAIL or rows_over > NEAR_FULL * m):
            tiers = grow_rows(tiers, rows_over, pos_np.shape[0])
        return self._stale(position, h, nbrs, capacity, tiers)

    def _grow_to_need(self, capacity: tuple, method_need: int, n: int) -> tuple:
        """Host: the method's capacities raised to what a run's build measured (``need[2]``); default: as is."""
        return capacity

    def _stale(self, position, h, nbrs: NeighborList | None, capacity, tiers, need=None) -> NeighborList:
        """A list of the given shapes with no entries that the next ``update`` rebuilds (reference_h = -inf:
        the skin test sees h grown without bound)."""
        k1, m, k2 = tiers
        n = position.shape[0]
        i32 = jnp.int32
        need = nbrs.need if need is None else need
        return NeighborList(idx=jnp.full((n, k1), n, i32), tail_row=jnp.full((m,), n, i32),
                            tail_idx=jnp.full((m, k2), n, i32), reference_position=position,
                            reference_h=jnp.full_like(h, -jnp.inf), overflow=jnp.int32(0),
                            n_builds=jnp.int32(0) if nbrs is None else nbrs.n_builds,
                            need=jnp.asarray(need, jnp.int32), capacity=capacity)

    def build(self, position, h, nbrs: NeighborList) -> NeighborList:
        """Jittable full rebuild with the capacities of ``nbrs`` (overflow bits are sticky)."""
        new = self._build(position, h, nbrs.capacity, nbrs.tiers)
        # the needs stop growing once the list has overflowed: later states were computed with a truncated list
        need = jnp.where(nbrs.overflow != 0, nbrs.need, jnp.maximum(new.need, nbrs.need))
        return eqx.tree_at(lambda n: (n.overflow, n.n_builds, n.need), new,
                           (new.overflow | nbrs.overflow, nbrs.n_builds + 1, need))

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

    # ---- internals -------------------------------------------------------------------------
    def _host_inputs(self, position, h):
        position = jnp.asarray(position)
        if not jnp.issubdtype(position.dtype, jnp.floating):
            position = position.astype(jnp.result_type(float))
        h = jnp.broadcast_to(jnp.asarray(h, position.dtype), position.shape[:1])
        pos_np, h_np = np.asarray(position), np.asarray(h)
        self._check_inputs(pos_np, h_np)
        self._check_host(pos_np, h_np)
        return position, h, pos_np, h_np

    def _stage1_until_fits(self, position, h, pos_np, h_np, capacity, slack, fit: bool):
        for _ in range(64):
            data, counts, overflow, info = _pairs_jit(self, position, h, capacity)
            code = int(overflow) & ~OVERFLOW_NEIGHBORS
            info = tuple(int(v) for v in info)
            if code == 0:
                # the list is built from this run's data (its own capacity: ``_compact`` reads both); the
                # fitted capacity (>= the measured need) is only what the in-run builds will use, so stage 1
                # is not compiled a second time for it (the ADT's stage 1 compiles for ~5 s at 4k particles)
                fitted = self._fit(capacity, info, slack) if fit else capacity
                return fitted, (data, capacity), np.asarray(counts)
            if code & VARIABLE_H:
                self._check_host(pos_np, h_np)
            if code & OVERFLOW_CELL_SIZE and self.box.any_periodic:
                self._check_periodic(h_np)
            capacity = self._grow(capacity, code, pos_np, h_np, info)
        raise RuntimeError(f"nnps: capacities did not converge (last overflow: {describe_overflow(code)})")

    def _stage2(self, data, counts, position, h, capacity, tiers, c_max) -> NeighborList:
        """The list from stage 1's ``data`` = (its arrays, the capacity they were computed with), recording
        ``capacity`` (the one later builds use)."""
        k1, m, k2 = tiers
        arrays, used = data
        full = _compact_jit(self, arrays, position, h, used, k1 + k2)
        idx, tail_row, tail_idx, tail_flag = _split_jit(full, jnp.asarray(counts), k1, m)
        overflow = jnp.int32((OVERFLOW_NEIGHBORS if c_max > k1 + k2 else 0) | int(tail_flag))
        need = jnp.asarray(_host_need(counts, c_max, k1, m), jnp.int32)
        return NeighborList(idx=idx, tail_row=tail_row, tail_idx=tail_idx, reference_position=position,
                            reference_h=h, overflow=overflow, n_builds=jnp.int32(1), need=need, capacity=capacity)

    def _build(self, position, h, capacity, tiers) -> NeighborList:
        """Jittable: both stages fused, split into the tiers ``(K1, M, K2)``."""
        k1, m, k2 = tiers
        data, counts, overflow, info = self._pairs(position, h, capacity)
        full = self._compact(data, position, h, capacity, k1 + k2)
        idx, tail_row, tail_idx, tail_flag = split_tiers(full, counts, k1, m)
        c_max = jnp.max(counts, initial=0).astype(jnp.int32)
        overflow = jnp.asarray(overflow, jnp.int32) | tail_flag | jnp.where(c_max > k1 + k2, OVERFLOW_NEIGHBORS, 0)
        need = jnp.stack([c_max, jnp.sum(counts > k1, dtype=jnp.int32) if m else jnp.int32(0),
                          jnp.asarray(info[0], jnp.int32) if info else jnp.int32(0)])
        return NeighborList(idx=idx, tail_row=tail_row, tail_idx=tail_idx, reference_position=position,
                            reference_h=h, overflow=overflow.astype(jnp.int32), n_builds=jnp.int32(1),
                            need=need, capacity=capacity)

    def _check_inputs(self, position: np.ndarray, h: np.ndarray):
        if position.ndim != 2 or position.shape[1] != self.box.dim:
            raise ValueError(f"position: expected shape [N, {self.box.dim}], got {position.shape}")
        if not np.all(np.isfinite(position)):
            raise ValueError("position: contains NaN or inf")
        if h.size and (not np.all(np.isfinite(h)) or np.any(h <= 0)):
            raise ValueError(f"h: must be finite and > 0, got range [{h.min()}, {h.max()}]")
        if self.box.any_periodic:
            self._check_periodic(h)

    def _check_periodic(self, h: np.ndarray):
        """A pair must have one image within the cut-off: kappa h_max + skin < L/2 on periodic axes."""
        if not h.size:
            return
        reach = self.kappa * float(h.max()) + self.skin
        for a, (per, length) in enumerate(zip(self.box.periodic, self.box.length)):
            if per and not reach < 0.5 * length:
                raise ValueError(f"h: kappa * h_max + skin = {reach:.6g} must be < half the periodic length "
                                 f"{0.5 * length:.6g} of axis {a} (minimum image)")

    def _max_reach(self, h):
        """Jittable: the largest cut-off kappa h_max + skin."""
        return self.kappa * jnp.max(h, initial=0.0) + self.skin

    def _periodic_bits(self, h):
        """Jittable: OVERFLOW_CELL_SIZE when the cut-off reaches half a periodic length."""
        if not self.box.any_periodic:
            return jnp.int32(0)
        half = min(0.5 * L for per, L in zip(self.box.periodic, self.box.length) if per)
        return jnp.where(self._max_reach(h) >= half, OVERFLOW_CELL_SIZE, 0).astype(jnp.int32)


def _grown_width(k: int, c_max: int, two_tiers: bool, slack: float) -> int:
    """The list width after an overflow of K (or a near-full K): a two-tier list widens only its tail rows, so it
    grows more (TAIL_GROWTH: one reallocation, one compile, fewer)."""
    grow = max(slack, TAIL_GROWTH) if two_tiers else slack
    return max(k + 1, int(math.ceil(max(k, c_max) * grow)))


def _host_need(counts, c_max: int, k1: int, m: int) -> tuple[int, int, int]:
    """``NeighborList.need`` from host-measured counts (no method need: the run's builds record it)."""
    return c_max, int(np.sum(np.asarray(counts) > k1)) if m else 0, 0


@eqx.filter_jit
def _pairs_jit(search: AbstractNeighborSearch, position, h, capacity):
    return search._pairs(position, h, capacity)


@eqx.filter_jit
def _split_jit(full, counts, k1, m):
    return split_tiers(full, counts, k1, m)


@eqx.filter_jit
def _compact_jit(search: AbstractNeighborSearch, data, position, h, capacity, k):
    return search._compact(data, position, h, capacity, k)


class AbstractCandidateSearch(AbstractNeighborSearch):
    """Generic two-stage build from per-row candidate supersets (``_prepare`` + ``_candidates``)."""

    @abc.abstractmethod
    def _prepare(self, position, h, capacity):
        """Jittable: (aux pytree, overflow bits) for the whole particle set."""

    @abc.abstractmethod
    def _candidates(self, aux, position, h, rows, capacity):
        """Jittable: candidate indices [B, M] for ``rows`` [B] (pad >= N); superset of neighbours."""

    def _block_rows(self, capacity, n: int, m: int) -> int:
        return int(max(1, min(n, _BLOCK_BUDGET // max(m, 1))))

    def _pairs(self, position, h, capacity):
        n = position.shape[0]
        aux, overflow = self._prepare(position, h, capacity)
        overflow = jnp.asarray(overflow, jnp.int32) | self._periodic_bits(h)
        if n == 0:
            return aux, jnp.zeros((0,), jnp.int32), overflow, ()
        counts = _filter_blocks(self, aux, position, h, capacity, None)
        return aux, counts, overflow, ()

    def _compact(self, aux, position, h, capacity, k):
        if position.shape[0] == 0:
            return jnp.zeros((0, k), jnp.int32)
        return _filter_blocks(self, aux, position, h, capacity, k)


def _filter_blocks(search: AbstractCandidateSearch, aux, position, h, capacity, k):
    """Counts [N] (k None) or the compacted idx [N, k]: candidates filtered block by block."""
    n = position.shape[0]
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
        d = search.box.displacement(position[rows_c][:, None, :], pos_pad[cand])
        r2 = jnp.sum(d * d, axis=-1)
        cut = search.cutoff(h[rows_c][:, None], h_pad[cand]) + search.skin
        keep = (cand < n) & (cand != rows_c[:, None]) & (r2 < cut * cut) & valid_row[:, None]
        if k is None:
            return jnp.sum(keep, axis=1, dtype=jnp.int32)
        return compact_rows(keep, cand.astype(jnp.int32), k, n)[0]

    out = jax.lax.map(one_block, rows_all)
    return out.reshape((n_blocks * b,) + out.shape[2:])[:n]
