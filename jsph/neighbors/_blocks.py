"""Block-to-block pair tests and their compaction, shared by the ADT and the cell lists.

A *block* is a small group of particles stored in fixed slots (a tree leaf, a cell): the block
table ``ids`` [nb, s] holds particle ids (pad N). Each block lists up to F *neighbour blocks*
(``nbr`` [nb, F], pad nb) that together hold every neighbour of its particles. Then

* ``block_words``: every particle of a block tests every particle of its neighbour blocks and
  keeps one bit word per (particle slot, neighbour block): bit t set when slot t of that block is
  a neighbour (r < kappa h_ij + skin, i != j). Positions are gathered once per block (not per
  particle) and the innermost axis is the neighbour block's slots, padded to 8, 16 or 32
  (XLA-CPU vectorises those ~5x better than odd widths).
* ``block_compact``: the words of each particle are compacted into the padded [N, K] neighbour
  matrix with popcounts (select the t-th set bit; no cumsum, no argsort), group of rows by group
  of rows: the work of a group follows its largest neighbour count, not K, and one row scatter
  per group writes the particle-ordered output.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

from ._bits import bit_length, pack_bits, popcount, prefix_rows, rank_in_word

#: pair tests per chunk of query blocks (bounds memory for 10^6 particles)
PAIR_BUDGET = 1 << 21


def slot_width(s: int) -> int:
    """Block slots padded to a power of two >= 8."""
    return max(8, 1 << (max(1, s) - 1).bit_length())


def block_tables(x, h, ids, n: int):
    """Padded block tables plus one empty block: x [nb+1, SJ, d], h [nb+1, SJ], ids [nb+1, SJ]
    (pad id N, pad x 0, pad h 0). ``ids`` [nb, s] (entries >= N are empty slots)."""
    nb, s = ids.shape
    sj = slot_width(s)
    ids = jnp.pad(ids, ((0, 1), (0, sj - s)), constant_values=n)
    ids = jnp.where(ids < n, ids, n)
    valid = ids < n
    pc = jnp.minimum(ids, max(n - 1, 0))
    bx = jnp.where(valid[..., None], x[pc], 0)
    bh = jnp.where(valid, h[pc], 0)
    return bx, bh, ids


def block_words(search, bx, bh, bid, nbr, s: int, n: int):
    """[nb * s, F] uint32: word (slot r of block b, neighbour f) has bit t set when slot t of
    block nbr[b, f] is a neighbour of slot r (r < search.cutoff(h_i, h_j) + search.skin)."""
    nb, f = nbr.shape
    sj = bx.shape[1]
    qc = max(1, min(nb, PAIR_BUDGET // max(1, s * sj * f)))
    n_chunks = -(-nb // qc)
    blocks = jnp.minimum(jnp.arange(n_chunks * qc, dtype=jnp.int32), nb).reshape(n_chunks, qc)
    nbr = jnp.concatenate([nbr, jnp.full((1, f), nb, nbr.dtype)])  # the empty block's row

    def chunk(q):
        xi, hi, idi = bx[q, :s], bh[q, :s], bid[q, :s]  # [qc, s, ...]
        nq = nbr[q]  # [qc, F]
        xj, hj, idj = bx[nq], bh[nq], bid[nq]  # [qc, F, SJ, ...]
        dv = search.box.displacement(xi[:, :, None, None, :], xj[:, None])
        r2 = jnp.sum(dv * dv, axis=-1)  # [qc, s, F, SJ]
        cut = search.cutoff(hi[:, :, None, None], hj[:, None]) + search.skin
        ok = (r2 < cut * cut) & (idj[:, None] < n) & (idj[:, None] != idi[:, :, None, None])
        ok = ok & (idi < n)[:, :, None, None]
        return pack_bits(ok)  # [qc, s, F]

    words = jax.lax.map(chunk, blocks)
    return words.reshape(n_chunks * qc * s, f)[: nb * s]


def block_counts(words, slot_of):
    """Neighbour count per particle [N] from the words and each particle's slot row."""
    return jnp.sum(popcount(words), axis=1, dtype=jnp.int32)[slot_of]


#: rows per block of the compaction and neighbour slots per chunk (see ``block_compact``)
COMPACT_ROWS = 512
COMPACT_CHUNK = 8


def block_compact(words, nbr, bid, slot_of, s: int, k: int, order=None):
    """The padded neighbour matrix idx [N, k] (pad N), neighbours in block order.

    words [R, F] uint32 (R = nb * s block-slot rows, ``block_words``), nbr [nb, F], bid
    [nb+1, SJ], slot_of [N] (the block slot of each particle), s slots per block; order [N]
    (optional): the particles in block order, given when many slots are empty (cells), so that
    only the N occupied rows are compacted; without it every slot is a row (tree leaves, full).

    Slot t of a particle's row holds its t-th neighbour: the t-th set bit of its bit string
    (word-major, ``_WordSelect``). The rows are taken in block order (spatially coherent: tree
    leaves or cells) in groups of ``COMPACT_ROWS``; a group computes only ceil(c_g / 8) chunks of
    8 slots, c_g = the largest neighbour count in the group (a ``while`` loop), not ceil(k / 8), and
    writes its rows into the particle-ordered output with one row scatter. So the cost follows
    the local neighbour counts plus one pass over the [N, k] output: the few crowded particles
    that set k (the anisotropic corners of a graded set) do not make every row pay for k slots.
    """
    n = slot_of.shape[0]
    if n == 0:
        return jnp.zeros((0, k), jnp.int32)
    f = words.shape[1]
    nb, sj = nbr.shape[0], bid.shape[1]
    # one word per neighbour block (two 16-slot blocks packed in one word measured slower)
    if order is None:
        r = words.shape[0]
        pid, row_slot = bid[:nb, :s].reshape(-1), jnp.arange(r, dtype=jnp.int32)
    else:
        r = n
        pid, row_slot = order.astype(jnp.int32), slot_of[jnp.minimum(order, n - 1)]
        words = words[row_slot]
    g = min(COMPACT_ROWS, -(-r // 8) * 8)
    n_grp = -(-r // g)
    pad = n_grp * g - r
    words = jnp.pad(words, ((0, pad), (0, 0)))
    pid = jnp.pad(pid, (0, pad), constant_values=n)
    pid = jnp.where(pid < n, pid, n + jnp.arange(n_grp * g, dtype=jnp.int32))  # empty: distinct, dropped
    row_block = jnp.pad(row_slot // s, (0, pad), constant_values=nb)
    base = jnp.concatenate([nbr, jnp.full((1, f), nb, nbr.dtype)]).astype(jnp.int32) * sj  # [nb+1, F]
    bid_flat = bid.reshape(-1)
    c = COMPACT_CHUNK
    kw = max(k, c)  # chunk starts are clamped to kw - c: the last chunk may overlap, never overrun
    zero = jnp.int32(0)

    def group(i, out):
        i = jnp.asarray(i, jnp.int32)  # fori_loop counters are int64 under x64
        w = jax.lax.dynamic_slice(words, (i * g, zero), (g, f))
        # word m belongs to neighbour block m: its tag is that block's offset in bid
        rows_base = base[jax.lax.dynamic_slice(row_block, (i * g,), (g,))]  # [g, F]
        sel = _WordSelect(w, rows_base, sj * f, (nb + 1) * sj)
        n_chunks = jnp.minimum((jnp.max(sel.total) + c - 1) // c, -(-kw // c)).astype(jnp.int32)

        def chunk(j, loc):
            j = jnp.asarray(j, jnp.int32)
            s0 = jnp.minimum(j * c, kw - c)
            slots = s0 + jnp.arange(c, dtype=jnp.int32)
            block_base, bit, valid = sel.select(slots)
            return jax.lax.dynamic_update_slice(
                loc, jnp.where(valid, bid_flat[block_base + bit], n), (zero, s0)
            )

        loc = jax.lax.fori_loop(zero, n_chunks, chunk, jnp.full((g, kw), n, jnp.int32))
        rows = jax.lax.dynamic_slice(pid, (i * g,), (g,))
        return out.at[rows].set(loc, mode="drop", unique_indices=True)

    # rows never written (particles a full cell could not place: OVERFLOW_CELL) stay empty
    out = jax.lax.fori_loop(zero, jnp.int32(n_grp), group, jnp.full((n, kw), n, jnp.int32))
    return out if kw == k else out[:, :k]


class _WordSelect:
    """Select the t-th set bit of rows of 32-bit words, chunk of slots by chunk.

    words [B, W] uint32, tag [B, W] int32 (a value carried with each word, < tag_limit);
    bits_max bounds the set bits per row. ``select(slots [C])`` returns (tag of the word holding
    slot t, the bit's position in that word, valid) [B, C] each. The word holding slot t is the
    last word whose exclusive prefix count e_m <= t: a chain of selects over the W words
    (vectorised; ~3x faster than a binary search with gathers), carrying e_m and the tag packed
    in one int32 where they fit; the rank t - e_m inside the word is found by a binary search
    over its low bits with popcounts.
    """

    def __init__(self, words, tag, bits_max: int, tag_limit: int):
        c = popcount(words)
        inc = prefix_rows(c)
        self.words, self.exc, self.total = words, inc - c, inc[:, -1]
        self.eb = bit_length(bits_max + 1)
        self.packed = bit_length(tag_limit + 1) + self.eb <= 31
        self.tag = tag
        self.key = (self.exc | jnp.left_shift(tag, self.eb)) if self.packed else self.exc

    def select(self, slots):
        b, nw = self.words.shape
        shape = (b, slots.shape[0])
        wk = jnp.broadcast_to(self.words[:, :1], shape)
        key = jnp.broadcast_to(self.key[:, :1], shape)
        tag = None if self.packed else jnp.broadcast_to(self.tag[:, :1], shape)
        for m in range(1, nw):
            take = self.exc[:, m : m + 1] <= slots
            wk = jnp.where(take, self.words[:, m : m + 1], wk)
            key = jnp.where(take, self.key[:, m : m + 1], key)
            if tag is not None:
                tag = jnp.where(take, self.tag[:, m : m + 1], tag)
        if self.packed:
            e, tag = key & ((1 << self.eb) - 1), jnp.right_shift(key, self.eb)
        else:
            e = key
        return tag, rank_in_word(wk, slots - e), slots < self.total[:, None]
