"""Pair quantities computed once per step and shared by every term (PySPH's WIJ, DWIJ).

For rows i (a contiguous slice of particles) and their neighbour slots k, with j = idx[i, k]:
x_ij = x_i - x_j (minimum image) [n, K, d], r_ij [n, K], h_ij [n, K], W_ij [n, K],
grad_i W_ij [n, K, d], mask [n, K]. Two averages of h (Shi et al. 2017 and
``../shared/reference/07_variable_h``):
  "mean":   h_ij = (h_i + h_j)/2,  W_ij = W(r_ij, h_ij)                  (the seed's eq. 1-2)
  "kernel": W_ij = (W(r_ij, h_i) + W(r_ij, h_j))/2, grad likewise      (Hernquist & Katz 1989)
Both are symmetric in i and j, so grad_i W_ij = -grad_j W_ji exactly and pair forces are
antisymmetric.
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp

from ..kernels import AbstractKernel
from ..space import Box
from .modes import HAverage


class PairGeometry(eqx.Module):
    """Pair quantities for rows [start, start+n); j = idx (pad = N gathers the dummy row)."""

    j: jnp.ndarray
    mask: jnp.ndarray
    dx: jnp.ndarray
    r: jnp.ndarray
    h: jnp.ndarray
    w: jnp.ndarray
    grad_w: jnp.ndarray


def pair_geometry(kernel: AbstractKernel, box: Box, position, h, idx, *, start: int = 0, stop=None,
                  h_average=HAverage.MEAN) -> PairGeometry:
    """Pair quantities for rows ``start:stop`` of the [N, K] neighbour matrix ``idx``."""
    h_average = HAverage.parse(h_average, "h_average")
    n = position.shape[0]
    dim = position.shape[1]
    stop = n if stop is None else stop
    j = idx[start:stop]
    mask = j < n
    jc = jnp.where(mask, j, 0)
    xi = position[start:stop, None, :]
    dx = box.displacement(xi, position[jc])
    r2 = jnp.sum(dx * dx, axis=-1)
    r = jnp.sqrt(jnp.where(r2 > 0, r2, 1.0)) * (r2 > 0)  # double-where: finite grads at r = 0
    hi = h[start:stop, None]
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


def pair_sum(term, pi, pj, geom: PairGeometry):
    """Sum over neighbours of a per-pair term: out_i = sum_k term(p_i, p_j(k), geom_ik).

    ``term`` is written for ONE pair (scalars and [d] vectors); it is lifted with a double
    ``vmap`` over rows and neighbour slots. ``pi`` leaves are [n, ...], ``pj`` and ``geom``
    leaves [n, K, ...]; masked slots contribute exactly zero because W and grad W are zero there.
    """
    per_row = jax.vmap(term, in_axes=(None, 0, 0))
    lifted = jax.vmap(per_row, in_axes=(0, 0, 0))
    vals = lifted(pi, pj, geom)
    return jax.tree_util.tree_map(lambda v: jnp.sum(v, axis=1), vals)
