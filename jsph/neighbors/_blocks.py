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
  matrix with popcounts (``_bits.select_bits``); no cumsum, no scatter.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

from ._bits import pack_bits, popcount, select_bits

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


def block_compact(words, nbr, bid, slot_of, s: int, k: int):
    """The padded neighbour matrix idx [N, k] (pad N), neighbours in block order."""
    n = slot_of.shape[0]
    if n == 0:
        return jnp.zeros((0, k), jnp.int32)
    nb, f = nbr.shape
    sj = bid.shape[1]
    per = 32 // sj  # neighbour blocks per 32-bit word
    rows = words[slot_of]  # [N, F] in particle order
    fp = -(-f // per) * per
    rows = jnp.pad(rows, ((0, 0), (0, fp - f)))
    shifts = jnp.arange(per, dtype=jnp.uint32) * sj
    packed = jnp.sum(jnp.left_shift(rows.reshape(n, fp // per, per), shifts), axis=-1, dtype=jnp.uint32)
    mk, bit, valid, _ = select_bits(packed, k)
    col = jnp.minimum(mk * per + bit // sj, f - 1)
    blk = jnp.take_along_axis(nbr[slot_of // s], col, axis=1)
    return jnp.where(valid, bid.reshape(-1)[blk * sj + bit % sj], n).astype(jnp.int32)
