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
        if not 2 <= leaf_size <= 32:  # one 32-bit word per (particle, leaf)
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
            data = (jnp.zeros((0, 1), jnp.uint32), jnp.zeros((1, 1), jnp.int32), empty, empty)
            return data, empty, jnp.int32(0), (jnp.int32(0),)
        levels, s, p = tree_layout(n, self.leaf_size)
        f_cap = min(f_cap, 2**levels)
        x = self.box.wrap(position)
        perm = self._build_tree(x, levels, s, p)
        leaf_x, leaf_h, leaf_id = self._leaf_tables(x, h, perm, levels, s)
        lo, hi, hm = self._node_boxes(leaf_x, leaf_h, leaf_id, levels, n)
        nbr_leaf, overflow, need = self._traverse(lo, hi, hm, levels, f_cap)
        words = self._leaf_pairs(leaf_x, leaf_h, leaf_id, nbr_leaf, s, n)  # [P, F]
        slot_of = jnp.zeros((p,), jnp.int32).at[perm].set(jnp.arange(p, dtype=jnp.int32),
                                                            unique_indices=True)[:n]
        counts = jnp.sum(popcount(words), axis=1)[slot_of]
        overflow = overflow | self._periodic_bits(h)
        data = (words, nbr_leaf, leaf_id, slot_of)
        return data, counts, overflow, (need,)

    def _build_tree(self, x, levels: int, s: int, p: int):
        """perm [P]: particle ids (dummies >= N) in tree order (leaf k owns slots [kS, (k+1)S)).

        State per axis a: ``key[a]`` [P], the quantised coordinate of the particle at position p
        of the axis-a order (sorted inside every node segment), and ``cross[a][b]`` [P], where that
        particle sits in the axis-b order. With these, "goes left" is known in every order without
        a gather (left = lower half of its node along the node's axis), and one stable partition
        (popcount prefix sums) plus one row scatter per axis moves each order to the next level.
        The levels are unrolled: an XLA-CPU while loop runs this body ~2.5x slower.
        """
        n, d = x.shape
        ib = bit_length(p)
        kb = 32 - ib
        if kb < 6:
            raise ValueError(f"BalancedADT: too many particles ({n}) for 32-bit sort keys")
        valid = jnp.arange(p) < n
        xp = jnp.concatenate([x, jnp.zeros((p - n, d), x.dtype)], axis=0)
        ids = jnp.arange(p, dtype=jnp.uint32)
        orders, keys, spans = [], [], []
        for a in range(d):
            q, span = quantised_keys(xp[:, a], valid, kb)
            packed = jnp.sort(jnp.left_shift(q, jnp.uint32(ib)) | ids)  # uint32 fast path
            orders.append((packed & jnp.uint32((1 << ib) - 1)).astype(jnp.int32))
            keys.append(jnp.right_shift(packed, jnp.uint32(ib)).astype(jnp.int32))
            spans.append(span)
        if d == 1 or levels == 0:
            return orders[0]
        pos = jnp.arange(p, dtype=jnp.int32)
        where_in = [jnp.zeros((p,), jnp.int32).at[o].set(pos, unique_indices=True) for o in orders]
        cross = [[where_in[b][orders[a]] for b in range(d) if b != a] for a in range(d)]
        others = [[b for b in range(d) if b != a] for a in range(d)]
        nn_max = 2 ** (levels - 1)  # nodes of the deepest level that still splits
        node_k = jnp.arange(nn_max, dtype=jnp.int32)

        def level(lev, state):
            order0, keys, cross = state
            shift = levels - lev  # seg = s << shift slots per node (dynamic: shifts only, no
            seg = jnp.left_shift(jnp.int32(s), shift)  # division by a traced value)
            half = seg // 2
            # longest axis of each node, from its first and last valid member on every axis
            first = jnp.minimum(node_k * seg, p - 1)
            last = jnp.clip(first + jnp.clip(n - first, 1, seg) - 1, 0, p - 1)
            ext = jnp.stack([(keys[a][last] - keys[a][first]).astype(spans[a].dtype) * spans[a]
                             for a in range(d)], axis=-1)
            axis_n = jnp.argmax(ext, axis=-1).astype(jnp.int32)
            split = _Split(s, shift, half)
            ax_p = axis_n[jnp.minimum(split.node(pos), nn_max - 1)]
            # left = lower half of the node along its axis, read in each order via the cross maps
            parts = []
            for a in range(d):
                f = split.lower(pos)
                for b, c in zip(others[a], cross[a]):
                    f = jnp.where(ax_p == b, split.lower(c), f)
                parts.append(_Partition(f, split))
            new_keys, new_cross = [], []
            for a in range(d):
                cols = [keys[a]] + [parts[b].new_position(c) for b, c in zip(others[a], cross[a])]
                if a == 0:
                    cols.append(order0)
                out = jnp.zeros((p, len(cols)), jnp.int32).at[parts[a].new_position(pos)].set(
                    jnp.stack(cols, axis=-1), unique_indices=True)
                new_keys.append(out[:, 0])
                new_cross.append([out[:, 1 + i] for i in range(len(others[a]))])
                if a == 0:
                    order0 = out[:, -1]
            return order0, new_keys, new_cross

        order0, _, _ = jax.lax.fori_loop(0, levels, level, (orders[0], keys, cross))
        return order0

    def _leaf_tables(self, x, h, perm, levels: int, s: int):
        """Leaf tables padded to SJ = 8, 16 or 32 slots (vectorisable), plus one empty leaf:
        x [nl+1, SJ, d], h [nl+1, SJ], id [nl+1, SJ] (pad id N, pad x 0, pad h 0)."""
        n, d = x.shape
        nl = 2**levels
        sj = _slot_width(s)
        ids = jnp.pad(perm.reshape(nl, s), ((0, 1), (0, sj - s)), constant_values=n)
        ids = jnp.where(ids < n, ids, n)
        valid = ids < n
        pc = jnp.minimum(ids, n - 1)
        leaf_x = jnp.where(valid[..., None], x[pc], 0)
        leaf_h = jnp.where(valid, h[pc], 0)
        return leaf_x, leaf_h, ids

    def _node_boxes(self, leaf_x, leaf_h, leaf_id, levels: int, n: int):
        """Per-level node boxes lo, hi [2^l + 1, d] and h_max [2^l + 1], bottom-up (exact); the
        last row of every level is a sentinel box that never matches."""
        d = leaf_x.shape[-1]
        vm = (leaf_id < n)[:-1]
        inf = jnp.asarray(jnp.inf, leaf_x.dtype)
        lo = [jnp.min(jnp.where(vm[..., None], leaf_x[:-1], inf), axis=1)]
        hi = [jnp.max(jnp.where(vm[..., None], leaf_x[:-1], -inf), axis=1)]
        hm = [jnp.max(leaf_h[:-1], axis=1)]
        for _ in range(levels):
            lo.insert(0, lo[0].reshape(-1, 2, d).min(axis=1))
            hi.insert(0, hi[0].reshape(-1, 2, d).max(axis=1))
            hm.insert(0, hm[0].reshape(-1, 2).max(axis=1))
        lo = [jnp.concatenate([a, jnp.full((1, d), inf)]) for a in lo]
        hi = [jnp.concatenate([a, jnp.full((1, d), -inf)]) for a in hi]
        hm = [jnp.concatenate([a, jnp.zeros((1,), a.dtype)]) for a in hm]
        return lo, hi, hm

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
        """Dual-tree, level-synchronous search: leaves near each leaf, [nl, F] (pad nl), the
        overflow bits and the widest frontier seen.

        At level l every node Q carries the list of level-l nodes whose box can hold a neighbour
        of a particle of Q. A child of Q takes the children of Q's list as candidates and keeps
        those near its own box. The work is ~4 F nl box tests in all (2^l queries at level l).
        """

        def keep(lev, q, nodes):  # q [Q] query node ids, nodes [Q, W] candidate node ids
            r = self._reach(hm[lev][q][:, None], hm[lev][nodes])
            d2 = self._box_dist2(lo[lev][q][:, None], hi[lev][q][:, None], lo[lev][nodes], hi[lev][nodes])
            return d2 <= r * r

        l0 = min(levels, int(math.floor(math.log2(f_cap))))
        nq = 2**l0
        q = jnp.arange(nq, dtype=jnp.int32)
        cand = jnp.broadcast_to(q, (nq, nq))
        front, cnt = compact_rows(keep(l0, q, cand), cand, f_cap, nq)
        need = jnp.max(cnt)
        overflow = jnp.int32(0)
        for lev in range(l0, levels):
            nq = 2 ** (lev + 1)
            ch = jnp.stack([2 * front, 2 * front + 1], axis=-1).reshape(front.shape[0], -1)
            ch = jnp.minimum(ch, nq)  # children of the sentinel: the next sentinel
            cand = jnp.repeat(ch, 2, axis=0)  # both children of a query share the candidates
            front, cnt = compact_rows(keep(lev + 1, jnp.arange(nq, dtype=jnp.int32), cand), cand, f_cap, nq)
            c_max = jnp.max(cnt)
            need = jnp.maximum(need, c_max)
            overflow = overflow | jnp.where(c_max > f_cap, OVERFLOW_STACK, 0)
        return front, overflow.astype(jnp.int32), need.astype(jnp.int32)

    def _leaf_pairs(self, leaf_x, leaf_h, leaf_id, nbr_leaf, s: int, n: int):
        """One bit word per (slot, neighbour leaf): bit t set when particle t of that leaf is a
        neighbour of the slot's particle. [P, F] uint32 (P = nl * S rows in tree order)."""
        nl, f = nbr_leaf.shape
        sj = leaf_x.shape[1]
        qc = max(1, min(nl, _PAIR_BUDGET // max(1, s * sj * f)))
        qc = 1 << (qc.bit_length() - 1)  # power of two: divides nl
        chunks = jnp.arange(nl, dtype=jnp.int32).reshape(nl // qc, qc)

        def chunk(q):
            xi, hi, idi = leaf_x[q, :s], leaf_h[q, :s], leaf_id[q, :s]  # [qc, S, ...]
            nb = nbr_leaf[q]  # [qc, F]
            xj, hj, idj = leaf_x[nb], leaf_h[nb], leaf_id[nb]  # [qc, F, SJ, ...]
            dv = self.box.displacement(xi[:, :, None, None, :], xj[:, None])
            r2 = jnp.sum(dv * dv, axis=-1)  # [qc, S, F, SJ]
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
        nl, f = nbr_leaf.shape
        sj = leaf_id.shape[1]
        s = words.shape[0] // nl
        per = 32 // sj  # neighbour leaves per 32-bit word
        rows = words[slot_of]  # [N, F] in particle order
        fp = -(-f // per) * per
        rows = jnp.pad(rows, ((0, 0), (0, fp - f)))
        shifts = jnp.arange(per, dtype=jnp.uint32) * sj
        packed = jnp.sum(jnp.left_shift(rows.reshape(n, fp // per, per), shifts), axis=-1, dtype=jnp.uint32)
        mk, bit, valid, _ = select_bits(packed, k)
        col = mk * per + bit // sj
        leaf = jnp.take_along_axis(nbr_leaf[slot_of // s], jnp.minimum(col, f - 1), axis=1)
        return jnp.where(valid, leaf_id.reshape(-1)[leaf * sj + bit % sj], n).astype(jnp.int32)


def _slot_width(s: int) -> int:
    """Leaf slots padded to a power of two >= 8 (XLA-CPU vectorises those ~5x better)."""
    return max(8, 1 << (max(1, s) - 1).bit_length())


class _Split:
    """Node arithmetic of one level: nodes of ``seg = s << shift`` slots, ``half`` = seg / 2."""

    def __init__(self, s: int, shift, half):
        self.s, self.shift, self.half = s, shift, half

    def node(self, q):
        return jnp.right_shift(q // self.s, self.shift)  # q // seg: a constant division, a shift

    def lower(self, q):
        """True where slot q lies in the lower half of its node."""
        return q - self.node(q) * (2 * self.half) < self.half


class _Partition:
    """Stable partition inside each node segment, ``half`` of the slots flagged in every
    segment: flagged elements first, then the rest, order kept.

    Only the flag words and their exclusive prefix counts are materialised ([P/32] each);
    ``new_position(q)`` evaluates the destination of any slots q from them. (A gather from a
    [P]-sized intermediate makes XLA-CPU fuse the whole producer into the gather, unvectorised,
    ~10x slower.)
    """

    def __init__(self, f, split: _Split):
        p = f.shape[0]
        p32 = -(-p // 32) * 32
        self.w = pack_bits(jnp.pad(f, (0, p32 - p)).reshape(-1, 32))
        c = popcount(self.w)
        self.wp = prefix_sum(c) - c  # exclusive prefix count per word
        self.split = split

    def new_position(self, q):
        word, bit = self.w[q >> 5], (q & 31).astype(jnp.uint32)
        flagged = (jnp.right_shift(word, bit) & 1) == 1
        g = self.wp[q >> 5] + popcount(word & (jnp.left_shift(jnp.uint32(1), bit) - 1))
        half = self.split.half
        node = self.split.node(q)
        excl = g - node * half  # flagged before q in its segment (each earlier one holds ``half``)
        local = q - node * (2 * half)
        return node * (2 * half) + jnp.where(flagged, excl, half + local - excl)
