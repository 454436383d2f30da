"""Smoothing-length models (``HMode``).

CONSTANT: one h for all particles, h = h_ratio * mean(spacing of fluid) (the seed's "constant h
          algorithm" applied to a graded model); the mean is written dx_0 + mean(dx - dx_0), which is
          the mean and is exactly dx_0 on a uniform model (so CONSTANT == FIXED bit for bit there).
FIXED:    h_i = h_ratio * dx_i from each particle's own spacing, kept for the whole run
          (Shi et al. 2017, h = 1.23 dx).
ADAPTIVE: h_i = h_ratio * (m_i / rho_i)^(1/d) from the current density (Monaghan 2005;
          ``../shared/reference/07_variable_h``), no grad-h correction terms. For a particle
          at its reference density with m_i = rho0 dx_i^d this equals the FIXED h.

``h_ratio`` is a scalar (one h/dx for every particle) or a pair (fine, coarse) for graded
models: the ratio then varies log-linearly with the particle's own spacing between the finest
and the coarsest fluid spacing (``h_ratio_field``), so the fine and coarse levels of a particle
diffusion model can be tuned (calibrated) separately.
"""

from __future__ import annotations

import jax.numpy as jnp

from .modes import HMode


def h_ratio_field(h_ratio, spacing, n_fluid: int):
    """h/dx per particle.

    Scalar ``h_ratio``: returned as is. Pair (r_fine, r_coarse):
        r_i = r_fine + (r_coarse - r_fine) t_i,  t_i = clip(ln(dx_i/dx_min) / ln(dx_max/dx_min), 0, 1),
    dx_min, dx_max the extreme fluid spacings; t_i = 0 on a uniform model. spacing [N] -> [N].
    """
    if jnp.ndim(h_ratio) == 0:
        return h_ratio
    if jnp.shape(h_ratio) != (2,):
        raise ValueError(f"h_ratio: must be a scalar or a pair (fine, coarse), got shape {jnp.shape(h_ratio)}")
    sp = spacing[:n_fluid] if n_fluid > 0 else spacing
    lo, hi = jnp.min(sp), jnp.max(sp)
    span = jnp.log(hi / lo)
    graded = span > 0
    t = jnp.where(graded, jnp.clip(jnp.log(spacing / lo) / jnp.where(graded, span, 1.0), 0.0, 1.0), 0.0)
    return h_ratio[0] + (h_ratio[1] - h_ratio[0]) * t


def smoothing_length(h_mode, spacing, mass, density, h_ratio, n_fluid: int, dim: int):
    """Per-particle h [N] for the given ``HMode``; spacing, mass, density are [N]; h_ratio scalar or [2]."""
    h_mode = HMode.parse(h_mode, "h_mode")
    ratio = h_ratio_field(h_ratio, spacing, n_fluid)  # the scalar itself, or [N]
    if h_mode is HMode.FIXED:
        return ratio * spacing
    if h_mode is HMode.CONSTANT:
        fluid = slice(0, n_fluid) if n_fluid > 0 else slice(None)
        h = ratio * spacing if jnp.ndim(ratio) else spacing
        ref = h[fluid][0] + jnp.mean(h[fluid] - h[fluid][0])
        return jnp.full_like(spacing, ref if jnp.ndim(ratio) else ratio * ref)
    return ratio * (mass / density) ** (1.0 / dim)
