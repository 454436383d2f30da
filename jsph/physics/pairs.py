"""Pair quantities computed once per step and shared by every term (PySPH's WIJ, DWIJ).

For rows i (a contiguous slice of particles) and their neighbour slots k, with j = idx[i, k]:
x_ij = x_i - x_j (minimum image) [n, K, d], r_ij [n, K], h_ij [n, K], W_ij [n, K],
grad_i W_ij [n, K, d], mask [n, K]. Two averages of h (Shi et al. 2017 and
``../shared/reference/07_variable_h``):
  "mean":   h_ij = (h_i + h_j)/2,  W_ij = W(r_ij, h_ij)                  (the seed's eq. 1-2)
  "kernel": W_ij = (W(r_ij, h_i) + W(r_ij, h_j))/2, grad likewise      (Hernquist & Katz 1989)
Both are symmetric in i and j, so grad_i W_ij = -grad_j W_ji exactly and pair forces are
antisymmetric.

A two-tier list (``neighbors/_list.py``) adds ``tail``: the same quantities for the tail rows
[M, K2] whose particles lie in the block, and ``tail_local`` [M], their row in the block (the block's
row count for tail rows of other blocks: their slots are all masked and their sums dropped), and
``tail_i`` [M], the particle of each tail row (a real one even for such rows).
``pair_sum`` adds the tail rows' sums into their rows.
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp

from ..kernels import AbstractKernel
from ..space import Box
from .modes import HAverage


class PairGeometry(eqx.Module):
    """Pair quantities for rows [start, start+n); j = idx (pad = N gathers the dummy row); ``tail``,
    ``tail_i`` (the tail rows' particles) and ``tail_local`` for a two-tier list (else None)."""

    j: jnp.ndarray
    mask: jnp.ndarray
    dx: jnp.ndarray
    r: jnp.ndarray
    h: jnp.ndarray
    w: jnp.ndarray
    grad_w: jnp.ndarray
    tail: "PairGeometry | None" = None
    tail_i: jnp.ndarray | None = None
    tail_local: jnp.ndarray | None = None


def pair_geometry(kernel: AbstractKernel, box: Box, position, h, idx, *, start: int = 0, stop=None,
                  h_average=HAverage.MEAN, tail_row=None, tail_idx=None) -> PairGeometry:
    """Pair quantities for rows ``start:stop`` of the [N, K1] neighbour matrix ``idx`` and, with
    ``tail_row`` [M] / ``tail_idx`` [M, K2] (a two-tier list, M > 0), for the tail rows in the block."""
    h_average = HAverage.parse(h_average, "h_average")
    n = position.shape[0]
    stop = n if stop is None else stop
    geom = _geometry(kernel, box, position, h, position[start:stop], h[start:stop], idx[start:stop], h_average)
    if tail_row is None or tail_row.shape[0] == 0 or tail_idx.shape[1] == 0:
        return geom
    inside = (tail_row >= start) & (tail_row < stop)
    # rows outside the block (and pad rows) keep a real particle as their row, with every slot masked and
    # their sums dropped: the terms never see a dummy row i (h = m = 0 there: NaN in a gradient's unused branch)
    rc = jnp.minimum(tail_row, n - 1)
    tail = _geometry(kernel, box, position, h, position[rc], h[rc], jnp.where(inside[:, None], tail_idx, n), h_average)
    return eqx.tree_at(lambda g: (g.tail, g.tail_i, g.tail_local), geom,
                       (tail, rc, jnp.where(inside, tail_row - start, stop - start)),
                       is_leaf=lambda x: x is None)


def _geometry(kernel, box, position, h, x_rows, h_rows, j, h_average) -> PairGeometry:
    n, dim = position.shape
    mask = j < n
    jc = jnp.where(mask, j, 0)
    dx = box.displacement(x_rows[:, None, :], position[jc])
    r2 = jnp.sum(dx * dx, axis=-1)
    r = jnp.sqrt(jnp.where(r2 > 0, r2, 1.0)) * (r2 > 0)  # double-where: finite grads at r = 0
    hi = h_rows[:, None]
    hj = h[jc]
    fmask = mask.astype(position.dtype)
    hij = 0.5 * (hi + hj)
    if h_average is HAverage.MEAN:
        w = kernel.w(r, hij, dim)
        gw = kernel.grad_w(dx, r, hij, dim)
    else:
        w = 0.5 * (kernel.w(r, hi, dim) + kernel.w(r, hj, dim))
        gw = 0.5 * (kernel.grad_w(dx, r, hi, dim) + kernel.grad_w(dx, r, hj, dim))
    return PairGeometry(j=jc, mask=mask, dx=dx, r=r, h=hij, w=w * fmask, grad_w=gw * fmask[..., None])


def gather(tree, j):
    """Gather neighbour values: every leaf [N, ...] -> [n, K, ...] at indices ``j``."""
    return jax.tree_util.tree_map(lambda a: a[j], tree)


def pair_sum(term, pi, padded, geom: PairGeometry):
    """Sum over neighbours of a per-pair term: out_i = sum_k term(p_i, p_j(k), geom_ik).

    ``term`` is written for ONE pair (scalars and [d] vectors); it is lifted with a double
    ``vmap`` over rows and neighbour slots. ``pi`` leaves are [n, ...] (the block's rows),
    ``padded`` the whole view with its dummy row N (``ParticleView.pad``), gathered here at the
    neighbours (ONE gather per tier for all the terms in ``term``); masked slots contribute exactly
    zero because W and grad W are zero there. A two-tier geometry adds its tail rows' sums.
    """
    out = _row_sums(term, pi, gather(padded, geom.j), geom)
    if geom.tail is None:
        return out
    t = geom.tail
    extra = _row_sums(term, gather(padded, geom.tail_i), gather(padded, t.j), t)
    return jax.tree_util.tree_map(lambda a, b: a.at[geom.tail_local].add(b, mode="drop"), out, extra)


def _row_sums(term, pi, pj, geom: PairGeometry):
    core = eqx.tree_at(lambda g: (g.tail, g.tail_i, g.tail_local), geom, (None, None, None),
                       is_leaf=lambda x: x is None) if geom.tail is not None else geom
    per_row = jax.vmap(term, in_axes=(None, 0, 0))
    lifted = jax.vmap(per_row, in_axes=(0, 0, 0))
    vals = lifted(pi, pj, core)
    return jax.tree_util.tree_map(lambda v: jnp.sum(v, axis=1), vals)
