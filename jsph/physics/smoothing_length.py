"""Smoothing-length models (``h_mode``).

"constant": one h for all particles, h = h_ratio * mean(spacing of fluid) (the seed's
            "constant h algorithm" applied to a graded model).
"fixed":    h_i = h_ratio * dx_i from each particle's own spacing, kept for the whole run
            (Shi et al. 2017, h = 1.23 dx).
"adaptive": h_i = h_ratio * (m_i / rho_i)^(1/d) from the current density (Monaghan 2005;
            ``../shared/reference/07_variable_h``), no grad-h correction terms. For a particle
            at its reference density with m_i = rho0 dx_i^d this equals the "fixed" h.

``h_ratio`` is a scalar (one h/dx for every particle) or a pair (fine, coarse) for graded
models: the ratio then varies log-linearly with the particle's own spacing between the finest
and the coarsest fluid spacing (``h_ratio_field``), so the fine and coarse levels of a particle
diffusion model can be tuned (calibrated) separately.
"""

from __future__ import annotations

import jax.numpy as jnp

H_MODES = ("constant", "fixed", "adaptive")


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


def smoothing_length(h_mode: str, spacing, mass, density, h_ratio, n_fluid: int, dim: int):
    """Per-particle h [N] for the given mode; spacing, mass, density are [N]; h_ratio scalar or [2]."""
    ratio = h_ratio_field(h_ratio, spacing, n_fluid)  # the scalar itself, or [N]
    if h_mode == "fixed":
        return ratio * spacing
    if h_mode == "constant":
        fluid = slice(0, n_fluid) if n_fluid > 0 else slice(None)
        if jnp.ndim(ratio) != 0:
            return jnp.full_like(spacing, jnp.mean((ratio * spacing)[fluid]))
        sp = spacing[fluid]
        # the mean; exactly the common value on a uniform model (so 'constant' == 'fixed' bitwise there)
        ref = jnp.where(jnp.all(sp == sp[0]), sp[0], jnp.mean(sp))
        return jnp.full_like(spacing, ratio * ref)
    if h_mode == "adaptive":
        return ratio * (mass / density) ** (1.0 / dim)
    raise ValueError(f"h_mode: must be one of {H_MODES}, got {h_mode!r}")
