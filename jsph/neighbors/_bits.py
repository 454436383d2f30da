"""Bit-level helpers that keep the neighbour searches free of slow XLA-CPU primitives.

On XLA's CPU backend a multi-operand ``sort`` (argsort) costs ~0.4 us per element, ``cumsum``
~8 ns per element and ``scatter`` ~4-7 ns per update, while fused elementwise work (including
``population_count``) costs well under 1 ns. The searches therefore

* sort only single-operand ``uint32`` arrays (XLA's fast path, ~5x faster than argsort), with the
  particle index packed into the low bits of the key (``packed_argsort``);
* represent "which candidates pass" as 32-bit words and compact them with popcounts instead of
  ``cumsum`` + ``scatter`` (``pack_bits``, ``select_bits``).
"""

from __future__ import annotations

import math

import jax.numpy as jnp
import numpy as np
from jax import lax


def bit_length(n: int) -> int:
    """Bits needed to store the integers 0..n-1 (at least 1)."""
    return max(1, int(math.ceil(math.log2(max(n, 2)))))


def pack_bits(mask):
    """[..., T] bool with T <= 32 -> [...] uint32 with bit t set where mask[..., t]."""
    t = mask.shape[-1]
    if t > 32:
        raise ValueError(f"pack_bits: at most 32 bits per word, got {t}")
    weights = jnp.left_shift(jnp.uint32(1), jnp.arange(t, dtype=jnp.uint32))
    return jnp.sum(jnp.where(mask, weights, jnp.uint32(0)), axis=-1, dtype=jnp.uint32)


def pack_rows(mask):
    """[R, T] bool -> [R, ceil(T/32)] uint32 words (bit t of the row is bit t%32 of word t//32)."""
    r, t = mask.shape
    nw = max(1, -(-t // 32))
    mask = jnp.pad(mask, ((0, 0), (0, nw * 32 - t)))
    return pack_bits(mask.reshape(r, nw, 32))


def popcount(words):
    return lax.population_count(words).astype(jnp.int32)


_SCAN_BLOCK = 64


def prefix_sum(c):
    """Inclusive prefix sum of a 1-D int32 array of counts (total < 2^24)."""
    return prefix_rows(c[None, :])[0] if c.shape[0] > 1 else c.astype(jnp.int32)


def prefix_rows(c):
    """Inclusive prefix sum along the last axis of [R, W] counts (row totals < 2^24): unrolled
    adds for W <= 64, else blocked triangular matmuls (exact in float32 below 2^24; XLA-CPU's
    ``cumsum`` costs ~8 ns/element and compiles slowly)."""
    r, w = c.shape
    if w <= 64:
        cols, acc = [], None
        for m in range(w):
            acc = c[:, m] if acc is None else acc + c[:, m]
            cols.append(acc)
        return jnp.stack(cols, axis=-1).astype(jnp.int32)
    b = _SCAN_BLOCK
    nb = -(-w // b)
    x = jnp.pad(c.astype(jnp.float32), ((0, 0), (0, nb * b - w))).reshape(r, nb, b)
    tri = jnp.asarray(np.triu(np.ones((b, b), np.float32)))
    within = jnp.einsum("rnb,bc->rnc", x, tri, precision=lax.Precision.HIGHEST)
    tot = within[:, :, -1].astype(jnp.int32)
    offs = prefix_rows(tot) - tot
    return (within + offs[:, :, None].astype(jnp.float32)).reshape(r, nb * b)[:, :w].astype(jnp.int32)


def rank_in_word(word, q):
    """Position [same shape] of the set bit of rank q (0-based) in 32-bit ``word``: the largest
    p with popcount(word & (2^p - 1)) <= q, by binary search over p (5 steps of popcounts)."""
    pos = jnp.zeros(q.shape, jnp.int32)
    for step in (16, 8, 4, 2, 1):  # probes stay <= 31: no shift by 32
        probe = pos + step
        below = word & (jnp.left_shift(jnp.uint32(1), probe.astype(jnp.uint32)) - 1)
        pos = jnp.where(popcount(below) <= q, probe, pos)
    return pos


def select_bits(words, k: int):
    """The first ``k`` set bits of each row, in order.

    words [R, W] uint32. Returns
    (word [R, k] int32, bit [R, k] int32, valid [R, k] bool, total [R] int32): slot s of row r holds
    the s-th set bit of the row's bit string (word-major), valid where s < total.
    """
    r, w = words.shape
    c = popcount(words)
    inc = prefix_rows(c)
    total = inc[:, -1] if w else jnp.zeros((r,), jnp.int32)
    exc = inc - c
    s = jnp.arange(k, dtype=jnp.int32)
    if w <= 64:
        # the word holding slot s is the last word whose exclusive prefix is <= s: a chain of
        # selects (vectorised; ~3x faster than a binary search with gathers), carrying the
        # prefix and the word index packed in one int32
        wk = jnp.broadcast_to(words[:, :1], (r, k))
        packed = jnp.zeros((r, k), jnp.int32)
        for m in range(1, w):
            e = exc[:, m : m + 1]
            sel = e <= s
            wk = jnp.where(sel, words[:, m : m + 1], wk)
            packed = jnp.where(sel, e | (m << 16), packed)
        base, mk = packed & 0xFFFF, jnp.right_shift(packed, 16)
    else:
        # many words (the generic all-pair path): binary search over the monotone prefix
        mk = jnp.zeros((r, k), jnp.int32)
        step = 1 << (bit_length(w) - 1)
        while step:
            probe = jnp.minimum(mk + step, w - 1)
            ok = (mk + step < w) & (jnp.take_along_axis(exc, probe, axis=1) <= s)
            mk = jnp.where(ok, mk + step, mk)
            step //= 2
        wk = jnp.take_along_axis(words, mk, axis=1)
        base = jnp.take_along_axis(exc, mk, axis=1)
    pos = rank_in_word(wk, s - base)  # the wanted bit inside its word
    valid = s < total[:, None]
    return mk, pos, valid, total


def compact_rows(mask, values, k: int, fill):
    """Keep values[r, t] where mask[r, t], in order, in k slots per row (pad ``fill``).

    Returns (out [R, k], count [R]); count may exceed k (the caller flags overflow).
    """
    r, t = mask.shape
    if t == 0 or r == 0:
        return jnp.full((r, k), fill, values.dtype), jnp.zeros((r,), jnp.int32)
    words = pack_rows(mask)
    mk, pos, valid, total = select_bits(words, k)
    col = jnp.minimum(mk * 32 + pos, t - 1)
    out = jnp.where(valid, jnp.take_along_axis(values, col, axis=1), fill)
    return out, total


def packed_argsort(key_u32, index_bits: int):
    """Stable argsort of keys already packed as ``(key << index_bits) | index`` (uint32).

    A single-operand uint32 sort is XLA-CPU's fast path; the index is read back from the low bits.
    """
    mask = jnp.uint32((1 << index_bits) - 1)
    return (lax.sort(key_u32) & mask).astype(jnp.int32)


def quantised_keys(c, valid, key_bits: int):
    """(keys, step): monotone integer keys in [0, 2^key_bits - 2] for coordinates c [P] (valid only):
    c quantised linearly over [min, max] of the valid entries; invalid entries get the largest key
    2^key_bits - 1. Coordinates closer than (max - min) / 2^key_bits tie (the sort then orders them
    by index), which may only make a tree split less even, never a search inexact. ``step`` is
    the coordinate length of one key unit."""
    dt = c.dtype
    big = jnp.asarray(np.finfo(np.dtype(dt)).max, dt)
    lo = jnp.min(jnp.where(valid, c, big))
    hi = jnp.max(jnp.where(valid, c, -big))
    span = jnp.where(hi > lo, hi - lo, jnp.ones((), dt))
    top = (1 << key_bits) - 2
    u = jnp.where(valid, (c - lo) / span, 0)
    q = jnp.clip(jnp.floor(u * top), 0, top).astype(jnp.uint32)
    return jnp.where(valid, q, jnp.uint32(top + 1)), span / top


def radix_argsort(key, key_max: int):
    """Stable argsort of int32 keys in [0, key_max) by LSD radix over packed uint32 sorts.

    Each pass sorts ``digit << index_bits | position`` (XLA-CPU's single-operand fast path),
    with as many digit bits as the index leaves free; most cell grids need one or two passes.
    """
    n = key.shape[0]
    ib = bit_length(n)
    db = 32 - ib
    if db < 4:
        raise ValueError(f"radix_argsort: too many elements ({n}) for 32-bit packed keys")
    kb = bit_length(key_max)
    pos = jnp.arange(n, dtype=jnp.uint32)
    mask = jnp.uint32((1 << ib) - 1)
    order = None
    for shift in range(0, kb, db):
        k = key if order is None else key[order]
        digit = jnp.right_shift(k.astype(jnp.uint32), jnp.uint32(shift)) & jnp.uint32((1 << db) - 1)
        src = (lax.sort(jnp.left_shift(digit, jnp.uint32(ib)) | pos) & mask).astype(jnp.int32)
        order = src if order is None else order[src]
    return jnp.arange(n, dtype=jnp.int32) if order is None else order
