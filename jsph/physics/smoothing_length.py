"""Smoothing-length models (``h_mode``).

"constant": one h for all particles, h = h_ratio * mean(spacing of fluid) (the seed's
            "constant h algorithm" applied to a graded model).
"fixed":    h_i = h_ratio * dx_i from each particle's own spacing, kept for the whole run
            (Shi et al. 2017, h = 1.23 dx).
"adaptive": h_i = h_ratio * (m_i / rho_i)^(1/d) from the current density (Monaghan 2005;
            ``../shared/reference/07_variable_h``), no grad-h correction terms. For a particle
            at its reference density with m_i = rho0 dx_i^d this equals the "fixed" h.
"""

from __future__ import annotations

import jax.numpy as jnp

H_MODES = ("constant", "fixed", "adaptive")


def smoothing_length(h_mode: str, spacing, mass, density, h_ratio, n_fluid: int, dim: int):
    """Per-particle h [N] for the given mode; spacing, mass, density are [N]."""
    if h_mode == "fixed":
        return h_ratio * spacing
    if h_mode == "constant":
        sp = spacing[:n_fluid] if n_fluid > 0 else spacing
        # the mean; exactly the common value on a uniform model (so 'constant' == 'fixed' bitwise there)
        ref = jnp.where(jnp.all(sp == sp[0]), sp[0], jnp.mean(sp))
        return jnp.full_like(spacing, h_ratio * ref)
    if h_mode == "adaptive":
        return h_ratio * (mass / density) ** (1.0 / dim)
    raise ValueError(f"h_mode: must be one of {H_MODES}, got {h_mode!r}")
