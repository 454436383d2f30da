"""Balanced alternating digital tree (B-ADT) emulated with sorted arrays.

Bonet & Peraire (1991) store geometric objects in a binary tree whose nodes bisect space
alternately along the coordinate axes. The balanced variant of Shi et al. (2017) places each
partition where half of the particle list goes to each child and splits along the longest axis
of the node's bounding box; the tree then has depth log2(N / leaf) whatever the particle
distribution (graded sets with dx_max/dx_min = 100 give the same tree shape as a lattice).

Layout (implicit, no pointers). With ``L`` levels and leaf size ``S`` (``S * 2^L >= N``, the
P - N padding slots are "dummies" sorted after every particle on every axis), the node ``k`` of
level ``l`` owns the contiguous slots ``[k P/2^l, (k+1) P/2^l)`` of the permutation ``perm``; its
children are ``2k`` and ``2k+1`` of level ``l+1``. Building keeps, for every axis, the particle
order sorted by (node, coordinate): one fast ``uint32`` sort per axis at the start, then per level
a stable partition (popcount prefix sums + one scatter per axis) moves the lower half along each
node's chosen axis to the left child. Bounding boxes and max h of every node are computed bottom-up
from the leaves, so they are exact whatever the rounding of the sort keys.

Search (level-synchronous, vectorised). The queries are the leaves, in tree order (spatially
coherent). Each query leaf Q keeps a frontier of at most F nodes per level; a node is kept when
the distance between its box and Q's box is below kappa * h_ij(h_max(Q), h_max(node)) + skin,
which bounds every pair criterion from above (h_ij = mean or max is monotone in both arguments),
so the final frontier lists every leaf that can hold a neighbour of any particle of Q. On periodic
axes the box distance is the minimum over the images. A frontier wider than F sets
OVERFLOW_STACK (the host grows F). Each particle of Q then tests the particles of those leaves
exactly (r < kappa h_ij + skin) and the results are stored as one bit word per (particle, leaf),
compacted with popcounts (``_bits.select_bits``).

Cost: build O(N log N) (d sorts + L partitions of O(N)); search O(N/S * L * F) box tests plus
O(N * F * S) pair tests, independent of the stretching ratio. Capacity: ``(frontier,)``.
"""

from __future__ import annotations

import math

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from ._base import AbstractNeighborSearch
from ._bits import bit_length, compact_rows, pack_bits, packed_argsort, popcount, prefix_sum, quantised_keys, select_bits
from ._improved_linked_list import _check_common
from ._list import OVERFLOW_STACK

#: pair tests per chunk of query leaves in the particle stage (bounds memory for 10^6 particles)
_PAIR_BUDGET = 1 << 21


def tree_layout(n: int, leaf_size: int) -> tuple[int, int, int]:
    """(levels L, leaf slots S, padded size P = S 2^L) for n particles (static)."""
    if n <= leaf_size:
        return 0, max(1, n), max(1, n)
    levels = int(math.ceil(math.log2(n / leaf_size)))
    s = int(math.ceil(n / 2**levels))
    return levels, s, s * 2**levels


class BalancedADT(AbstractNeighborSearch):
    """Balanced ADT (median split along the longest axis, bucketed leaves), exact for any h.

    leaf_size: the most particles per leaf (2..32; one bit word per particle and leaf).
    """

    leaf_size: int = eqx.field(static=True)

    def __init__(self, box, *, kappa: float = 2.0, skin: float = 0.0, pair_h: str = "mean",
                 leaf_size: int | None = None):
        _check_common(kappa, skin, pair_h)
        leaf_size = (16 if box.dim <= 2 else 32) if leaf_size is None else int(leaf_size)
        if not 2 <= leaf_size <= 32:
            raise ValueError(f"leaf_size: must be in 2..32 (one 32-bit word per leaf), got {leaf_size}")
        self.box, self.kappa, self.skin, self.pair_h = box, float(kappa), float(skin), pair_h
        self.leaf_size = leaf_size

    # ---- capacities ------------------------------------------------------------------------
    def _initial_capacity(self, position, h):
        levels, _, _ = tree_layout(position.shape[0], self.leaf_size)
        guess = {1: 4, 2: 16, 3: 48}[self.box.dim]
        return (max(1, min(guess, 2**levels)),)

    def _grow(self, capacity, overflow, position, h, info):
        (f,) = capacity
        if overflow & OVERFLOW_STACK:
            need = info[0] if info else 0
            f = max(int(math.ceil(1.5 * f)) + 1, need + 1)
        levels, _, _ = tree_layout(position.shape[0], self.leaf_size)
        return (min(f, 2**levels),)

    def _fit(self, capacity, info, slack):
        need = max(1, info[0])
        return (need + max(1, int(round(0.1 * need))),)

    # ---- stage 1 ---------------------------------------------------------------------------
    def _pairs(self, position, h, capacity):
        (f_cap,) = capacity
        n, d = position.shape
        if n == 0:
            empty = jnp.zeros((0,), jnp.int32)
            return (jnp.zeros((0, 1), jnp.uint32), jnp.zeros((1, 1), jnp.int32), empty, empty), \
                empty, jnp.int32(0), (jnp.int32(0),)
        levels, s, p = tree_layout(n, self.leaf_size)
        x = self.box.wrap(position)
        perm = self._build_tree(x, levels, s, p)
        lo, hi, hm, leaf_x, leaf_h, leaf_id = self._node_boxes(x, h, perm, levels, s, p)
        f_cap = min(f_cap, 2**levels)
        nbr_leaf, overflow, need = self._traverse(lo, hi, hm, levels, f_cap)
        words = self._leaf_pairs(leaf_x, leaf_h, leaf_id, nbr_leaf, n)  # [P, F]
        slot_of = jnp.zeros((p,), jnp.int32).at[perm].set(jnp.arange(p, dtype=jnp.int32),
                                                            unique_indices=True)[:n]
        counts = jnp.sum(popcount(words), axis=1)[slot_of]
        overflow = overflow | self._periodic_bits(h)
        data = (words, nbr_leaf, leaf_id.reshape(-1), slot_of)
        return data, counts, overflow, (need,)

    def _build_tree(self, x, levels: int, s: int, p: int):
        """perm [P]: particle ids (dummies >= N) in tree order (leaf k owns slots [kS, (k+1)S))."""
        n, d = x.shape
        ib = bit_length(p)
        kb = 32 - ib
        if kb < 6:
            raise ValueError(f"BalancedADT: too many particles ({n}) for 32-bit sort keys")
        valid = jnp.arange(p) < n
        xp = jnp.concatenate([x, jnp.zeros((p - n, d), x.dtype)], axis=0)
        ids = jnp.arange(p, dtype=jnp.uint32)
        orders = []
        for a in range(d):
            q = quantised_keys(xp[:, a], valid, kb)
            orders.append(packed_argsort(jnp.left_shift(q, jnp.uint32(ib)) | ids, ib))
        orders = jnp.stack(orders)  # [d, P]: per axis, sorted by (node, coordinate)
        if d == 1 or levels == 0:
            return orders[0]
        nn_max = 2 ** (levels - 1)  # nodes of the deepest level that still splits
        pos = jnp.arange(p, dtype=jnp.int32)
        node_k = jnp.arange(nn_max, dtype=jnp.int32)

        def level(lev, orders):
            seg = jnp.left_shift(jnp.int32(s), levels - lev)  # slots per node at this level
            half = seg // 2
            node = pos // seg
            st = node * seg
            # longest axis of each node, from its first and last valid member on every axis
            first = jnp.minimum(node_k * seg, p - 1)
            last = jnp.clip(first + jnp.clip(n - first, 1, seg) - 1, 0, p - 1)
            ext = jnp.stack([xp[orders[a][last], a] - xp[orders[a][first], a] for a in range(d)], axis=-1)
            axis_n = jnp.argmax(ext, axis=-1).astype(jnp.int32)  # [nn_max]
            ax_p = axis_n[jnp.minimum(node, nn_max - 1)]
            left_of = (pos - st) < half
            # the lower half along the node's axis goes left (particle space: one scatter)
            src = orders[0]
            for a in range(1, d):
                src = jnp.where(ax_p == a, orders[a], src)
            is_left = jnp.zeros((p,), bool).at[src].set(left_of, unique_indices=True)
            new = []
            for a in range(d):
                f = jnp.where(ax_p == a, left_of, is_left[orders[a]])
                newpos = _stable_partition(f, st, half, pos)
                new.append(jnp.zeros((p,), jnp.int32).at[newpos].set(orders[a], unique_indices=True))
            return jnp.stack(new)

        orders = jax.lax.fori_loop(0, levels, level, orders)
        return orders[0]

    def _node_boxes(self, x, h, perm, levels: int, s: int, p: int):
        """Node boxes in heap layout (node k of level l at 2^l - 1 + k; lo, hi [H+1, d], h_max [H+1],
        H = 2^(L+1) - 1, the last row a never-matching sentinel) and the leaf tables
        (x [nl+1, S, d], h [nl+1, S], id [nl+1, S], pad id N; the last leaf is empty)."""
        n, d = x.shape
        nl = 2**levels
        valid = perm < n
        pc = jnp.minimum(perm, n - 1)
        lx = jnp.where(valid[:, None], x[pc], 0).reshape(nl, s, d)
        lh = jnp.where(valid, h[pc], 0).reshape(nl, s)
        lid = jnp.where(valid, perm, n).reshape(nl, s)
        vm = valid.reshape(nl, s)
        inf = jnp.asarray(jnp.inf, x.dtype)
        lo, hi = [jnp.min(jnp.where(vm[..., None], lx, inf), axis=1)], [jnp.max(jnp.where(vm[..., None], lx, -inf), axis=1)]
        hm = [jnp.max(lh, axis=1)]
        for _ in range(levels):
            lo.insert(0, lo[0].reshape(-1, 2, d).min(axis=1))
            hi.insert(0, hi[0].reshape(-1, 2, d).max(axis=1))
            hm.insert(0, hm[0].reshape(-1, 2).max(axis=1))
        lo = jnp.concatenate(lo + [jnp.full((1, d), inf)])
        hi = jnp.concatenate(hi + [jnp.full((1, d), -inf)])
        hm = jnp.concatenate(hm + [jnp.zeros((1,), h.dtype)])
        leaf_x = jnp.concatenate([lx, jnp.zeros((1, s, d), x.dtype)])
        leaf_h = jnp.concatenate([lh, jnp.zeros((1, s), h.dtype)])
        leaf_id = jnp.concatenate([lid, jnp.full((1, s), n, jnp.int32)])
        return lo, hi, hm, leaf_x, leaf_h, leaf_id

    def _reach(self, h_a, h_b):
        """Upper bound of the pair cut-off between two nodes, with a rounding margin."""
        r = self.cutoff(h_a, h_b) + self.skin
        return r * (1 + 64 * jnp.finfo(r.dtype).eps)

    def _box_dist2(self, qlo, qhi, nlo, nhi):
        gap = jnp.maximum(jnp.maximum(nlo - qhi, qlo - nhi), 0)
        if self.box.any_periodic:
            L = jnp.asarray(self.box.length, gap.dtype)
            per = jnp.asarray(self.box.periodic)
            for sgn in (-1.0, 1.0):
                g = jnp.maximum(jnp.maximum(nlo + sgn * L - qhi, qlo - nhi - sgn * L), 0)
                gap = jnp.where(per, jnp.minimum(gap, g), gap)
        return jnp.sum(gap * gap, axis=-1)

    def _traverse(self, lo, hi, hm, levels: int, f_cap: int):
        """Leaves near each leaf: [nl, F] (pad nl), overflow bits, widest frontier seen."""
        nq = 2**levels
        sentinel = lo.shape[0] - 1
        first_leaf = nq - 1
        qlo = lo[first_leaf : first_leaf + nq, None]
        qhi = hi[first_leaf : first_leaf + nq, None]
        qh = hm[first_leaf : first_leaf + nq, None]

        def keep(nodes):
            r = self._reach(qh, hm[nodes])
            return self._box_dist2(qlo, qhi, lo[nodes], hi[nodes]) <= r * r

        l0 = min(levels, int(math.floor(math.log2(f_cap))))
        w0 = 2**l0
        start = jnp.broadcast_to(jnp.arange(w0 - 1, 2 * w0 - 1, dtype=jnp.int32), (nq, w0))
        front, cnt = compact_rows(keep(start), start, f_cap, sentinel)
        need = jnp.max(cnt)

        def level(_, carry):
            front, need, overflow = carry
            ch = jnp.stack([2 * front + 1, 2 * front + 2], axis=-1).reshape(nq, -1)
            ch = jnp.where(ch > sentinel, sentinel, ch)  # children of the sentinel
            front, cnt = compact_rows(keep(ch), ch, f_cap, sentinel)
            c_max = jnp.max(cnt)
            overflow = overflow | jnp.where(c_max > f_cap, OVERFLOW_STACK, 0)
            return front, jnp.maximum(need, c_max), overflow

        front, need, overflow = jax.lax.fori_loop(l0, levels, level, (front, need, jnp.int32(0)))
        leaves = jnp.where(front == sentinel, nq, front - first_leaf)
        return leaves, overflow.astype(jnp.int32), need.astype(jnp.int32)

    def _leaf_pairs(self, leaf_x, leaf_h, leaf_id, nbr_leaf, n: int):
        """One bit word per (slot, neighbour leaf): bit t set when particle t of that leaf is a
        neighbour of the slot's particle. [P, F] uint32."""
        nl, f = nbr_leaf.shape
        s = leaf_x.shape[1]
        qc = max(1, min(nl, _PAIR_BUDGET // max(1, s * s * f)))
        qc = 1 << (qc.bit_length() - 1)  # power of two: divides nl
        chunks = jnp.arange(nl, dtype=jnp.int32).reshape(nl // qc, qc)

        def chunk(q):
            xi, hi, idi = leaf_x[q], leaf_h[q], leaf_id[q]  # [qc, S, ...]
            nb = nbr_leaf[q]  # [qc, F]
            xj, hj, idj = leaf_x[nb], leaf_h[nb], leaf_id[nb]  # [qc, F, S, ...]
            dv = self.box.displacement(xi[:, :, None, None, :], xj[:, None])
            r2 = jnp.sum(dv * dv, axis=-1)  # [qc, S, F, S]
            cut = self.cutoff(hi[:, :, None, None], hj[:, None]) + self.skin
            ok = (r2 < cut * cut) & (idj[:, None] < n) & (idj[:, None] != idi[:, :, None, None])
            ok = ok & (idi < n)[:, :, None, None]
            return pack_bits(ok)  # [qc, S, F]

        words = jax.lax.map(chunk, chunks)
        return words.reshape(nl * s, f)

    # ---- stage 2 ---------------------------------------------------------------------------
    def _compact(self, data, position, h, capacity, k):
        words, nbr_leaf, leaf_id, slot_of = data
        n = slot_of.shape[0]
        if n == 0:
            return jnp.zeros((0, k), jnp.int32)
        s = leaf_id.shape[0] // (nbr_leaf.shape[0] + 1)
        rows = words[slot_of]  # [N, F] in particle order
        leaf_of = slot_of // s
        mk, bit, valid, _ = select_bits(rows, k, bits_per_word=s)
        leaf = jnp.take_along_axis(nbr_leaf[leaf_of], mk, axis=1)
        return jnp.where(valid, leaf_id[leaf * s + bit], n).astype(jnp.int32)


def _stable_partition(f, st, half, pos):
    """New positions of a stable partition inside each node segment (slots from ``st``, ``half``
    of them flagged in every segment): flagged elements first, then the rest, order kept.
    f [P] bool, st [P] segment start of each slot, pos [P] = arange."""
    p = f.shape[0]
    p32 = -(-p // 32) * 32
    w = pack_bits(jnp.pad(f, (0, p32 - p)).reshape(-1, 32))
    c = popcount(w)
    wp = prefix_sum(c) - c  # exclusive prefix per word
    t = jnp.arange(32, dtype=jnp.uint32)
    below = popcount(w[:, None] & (jnp.left_shift(jnp.uint32(1), t) - 1))
    g = (wp[:, None] + below).reshape(-1)[:p]  # exclusive prefix count of f over the array
    excl = g - g[st]  # ... inside the segment
    return st + jnp.where(f, excl, half + (pos - st) - excl)
