"""Blow-up detection: bits of ``StepInfo.bad`` computed from the fluid rows after each step."""

from __future__ import annotations

import jax.numpy as jnp

#: bits of StepInfo.bad
BAD_NONFINITE, BAD_OUTSIDE, BAD_DENSITY = 1, 2, 4
BAD_NAMES = {BAD_NONFINITE: "non-finite values", BAD_OUTSIDE: "particles left the domain",
             BAD_DENSITY: "density outside [0.5, 2] rho0"}


def blowup_bits(scheme, p, params):
    """(bad bitmask int32, number of fluid particles flagged) for particles ``p``."""
    f = scheme.layout.fluid
    x, v, rho = p.position[f], p.velocity[f], p.density[f]
    finite = jnp.all(jnp.isfinite(x), axis=-1) & jnp.all(jnp.isfinite(v), axis=-1) & jnp.isfinite(rho)
    lo = jnp.asarray(scheme.box.lo, x.dtype)
    hi = jnp.asarray(scheme.box.hi, x.dtype)
    inside = jnp.all((x >= lo) & (x <= hi), axis=-1)
    ratio = rho / params.rho0[p.material[f]]
    sane = (ratio > 0.5) & (ratio < 2.0)
    bad = (jnp.where(jnp.any(~finite), BAD_NONFINITE, 0) | jnp.where(jnp.any(~inside & finite), BAD_OUTSIDE, 0)
           | jnp.where(jnp.any(~sane & finite), BAD_DENSITY, 0))
    return bad.astype(jnp.int32), jnp.sum(~finite | ~inside | ~sane).astype(jnp.int32)
