"""Generalised wall boundary condition (Adami, Hu & Adams 2012, eqs. 22-28).

For a wall (dummy) particle w, sums over its fluid neighbours f:
    p_w = [sum_f p_f W_wf + (g - a_w) . sum_f rho_f x_wf W_wf] / sum_f W_wf,
    vtilde_w = sum_f v_f W_wf / sum_f W_wf,    v_ghost = 2 v_w - vtilde_w   (no-slip),
    rho_w = EOS^-1(p_w).
A wall with no fluid neighbour gets the background pressure and the wall velocity. Free-slip uses v_ghost = v_w.
"""

from __future__ import annotations

import jax.numpy as jnp


def wall_sums(pi, pj, g):
    """One (wall i, particle j) pair's contributions: (W, p W, rho x W [d], v W [d]) from fluid j."""
    w = g.w * pj.fluid
    return w, pj.p * w, pj.rho * g.dx * w, pj.v * w


def wall_state(sums, gravity, wall_acceleration, wall_velocity, no_slip: bool, p_background=0.0):
    """Combine the sums into (p_w, v_ghost) for every wall row (p_background where no fluid is near)."""
    sw, spw, srxw, svw = sums
    has = sw > 0
    safe = jnp.where(has, sw, 1.0)
    p = jnp.where(has, (spw + jnp.sum((gravity - wall_acceleration) * srxw, axis=-1)) / safe, p_background)
    vtilde = jnp.where(has[:, None], svw / safe[:, None], wall_velocity)
    v_ghost = 2.0 * wall_velocity - vtilde if no_slip else wall_velocity
    return p, v_ghost
