"""Pressure probes: the pressure at given points, kernel-interpolated from the fluid, Shepard-normalised.

    p(x_k) = sum_j p_j W(|x_k - x_j|, h_j) V_j / sum_j W(|x_k - x_j|, h_j) V_j,   V_j = m_j / rho_j,

over the fluid particles j (walls carry extrapolated, not physical, pressure). The Shepard
denominator (Shepard 1968) makes the interpolation exact for a constant field and removes the
deficiency of a support truncated by a wall or the free surface, which is where pressure sensors
sit (the same estimate as DualSPHysics' MeasureTool, Crespo et al. 2015; PySPH's
``SPHInterpolate`` with ``shepard`` correction). Each particle contributes with its own h_j (the
scatter view), so the estimate is the same form for variable h. A point with no fluid particle
within its support (a dry sensor) reads 0 (gauge pressure of the air).

Brute force over all fluid particles: [P, N] kernel values per call, for a few probes much less
than one pair stage (P = 4 probes, N = 20k: 80k values vs N K ~ 600k pairs, several terms each).
Pure JAX: called inside ``jax.jit`` by the driver at the probe rate, differentiable.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp


def probe_pressure(points, position, pressure, mass, density, h, fluid, kernel):
    """Shepard-normalised kernel interpolation of ``pressure`` at ``points`` [P, d] -> [P].

    ``fluid`` [N] bool selects the particles that contribute (the fluid rows)."""
    dim = position.shape[1]
    volume = jnp.where(fluid, mass / density, 0.0)

    def one(x):
        r = jnp.linalg.norm(x[None, :] - position, axis=1)
        w = kernel.w(r, h, dim) * volume
        total = jnp.sum(w)
        return jnp.where(total > 0, jnp.sum(w * pressure) / jnp.where(total > 0, total, 1.0), 0.0)

    return jax.vmap(one)(jnp.asarray(points, position.dtype))

