"""Closed forms for the small (d x d, d <= 3) matrices of the per-particle corrections: the smallest
eigenvalue of a symmetric part and the inverse, batched over particles. A batched LAPACK call per 2 x 2 or
3 x 3 matrix is slower than a whole pair sum on a CPU; these are a few fused element-wise operations. Used
by the free-surface indicator and the kernel-gradient corrections (``free_surface.py``,
``viscous_correction.py``, ``viscous_stress.py``)."""

from __future__ import annotations

import jax
import jax.numpy as jnp


def smallest_eigenvalue(moment):
    """[n] the smallest eigenvalue of the symmetric part of M_i [n, d, d], in closed form; no gradient flows
    through it (it only enters comparisons)."""
    m = jax.lax.stop_gradient(moment)
    a = 0.5 * (m + jnp.swapaxes(m, -1, -2))
    d = a.shape[-1]
    if d == 1:
        return a[..., 0, 0]
    if d == 2:
        mean, half = 0.5 * (a[..., 0, 0] + a[..., 1, 1]), 0.5 * (a[..., 0, 0] - a[..., 1, 1])
        return mean - jnp.sqrt(half * half + a[..., 0, 1] ** 2)
    # 3 x 3: the trigonometric solution of the characteristic cubic (Smith 1961)
    q = jnp.trace(a, axis1=-2, axis2=-1) / 3.0
    off = a[..., 0, 1] ** 2 + a[..., 0, 2] ** 2 + a[..., 1, 2] ** 2
    diag = sum((a[..., k, k] - q) ** 2 for k in range(3))
    p = jnp.sqrt((diag + 2.0 * off) / 6.0)
    safe = jnp.where(p > 0, p, 1.0)
    b = (a - q[..., None, None] * jnp.eye(3, dtype=a.dtype)) / safe[..., None, None]
    det = (b[..., 0, 0] * (b[..., 1, 1] * b[..., 2, 2] - b[..., 1, 2] * b[..., 2, 1])
           - b[..., 0, 1] * (b[..., 1, 0] * b[..., 2, 2] - b[..., 1, 2] * b[..., 2, 0])
           + b[..., 0, 2] * (b[..., 1, 0] * b[..., 2, 1] - b[..., 1, 1] * b[..., 2, 0]))
    phi = jnp.arccos(jnp.clip(0.5 * det, -1.0, 1.0)) / 3.0
    return jnp.where(p > 0, q + 2.0 * p * jnp.cos(phi + 2.0 * jnp.pi / 3.0), q)


def inverse(m):
    """Inverse of [n, d, d] matrices (d <= 3) by the adjugate: no batched LAPACK call."""
    d = m.shape[-1]
    if d == 1:
        return 1.0 / m
    if d == 2:
        det = m[..., 0, 0] * m[..., 1, 1] - m[..., 0, 1] * m[..., 1, 0]
        adj = jnp.stack([jnp.stack([m[..., 1, 1], -m[..., 0, 1]], -1), jnp.stack([-m[..., 1, 0], m[..., 0, 0]], -1)], -2)
        return adj / det[..., None, None]
    cof = jnp.stack([jnp.cross(m[..., 1, :], m[..., 2, :]), jnp.cross(m[..., 2, :], m[..., 0, :]),
                     jnp.cross(m[..., 0, :], m[..., 1, :])], -2)  # rows: the cofactor vectors, = adj^T
    det = jnp.sum(m[..., 0, :] * cof[..., 0, :], -1)
    return jnp.swapaxes(cof, -1, -2) / det[..., None, None]
