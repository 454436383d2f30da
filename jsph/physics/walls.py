"""Generalised wall boundary condition (Adami, Hu & Adams 2012, eqs. 22-28).

For a wall (dummy) particle w, sums over its fluid neighbours f:
    p_w = [sum_f p_f W_wf + (g - a_w) . sum_f rho_f x_wf W_wf] / sum_f W_wf,
    vtilde_w = sum_f v_f W_wf / sum_f W_wf,    v_ghost = 2 v_w - vtilde_w   (no-slip),
    rho_w = EOS^-1(p_w).
A wall with no fluid neighbour gets the background pressure and the wall velocity. Free-slip uses v_ghost = v_w.

Free-slip side walls (``scheme.stages.WallBoundary(free_slip=..., inner=...)``) also push the fluid along
their normal only: the stage writes the auxiliary field ``wall_push_axes`` [N, d] (1 on the axes along which a
particle's pressure acts on its neighbours: every axis for fluid, bottom/top and corner rows, the wall's
normal axis alone for a side-wall row), and the pressure terms multiply neighbour j's pair force by it
(``push_axes``). A continuum free-slip wall exerts normal stress only; the dummy particles' pressure has a
tangential part from their lattice (a particle sliding past them is pushed to and fro), which at the
hydrostatic pressure of the Hysing box held the flow along the side walls back (docs/multiphase.md).
"""

from __future__ import annotations

import jax.numpy as jnp


#: auxiliary field [N, d]: the axes along which each particle's pressure pushes its neighbours (see above)
WALL_PUSH_AXES = "wall_push_axes"


def push_axes(pj, force):
    """Neighbour j's pair force ``force`` [d] on i restricted to the axes along which j pushes (the normal of a
    free-slip side wall; unchanged when no stage wrote ``wall_push_axes``)."""
    axes = pj.aux.get(WALL_PUSH_AXES)
    return force if axes is None else force * axes


def side_wall_axes(x, n_fluid: int, free_slip, inner):
    """[N, d] ``wall_push_axes``: wall rows outside the inner box ``inner`` = (lo, hi) on exactly one axis,
    a free-slip one, push along that axis only; every other row along every axis."""
    n, d = x.shape
    lo, hi = (jnp.asarray(v, x.dtype) for v in inner)
    outside = (x < lo) | (x > hi)  # [N, d]
    single = jnp.sum(outside, axis=1) == 1
    wall = jnp.arange(n) >= n_fluid
    axes = jnp.ones((n, d), x.dtype)
    for axis in sorted({int(r[0]) for r in free_slip}):
        side = wall & single & outside[:, axis]
        axes = jnp.where(side[:, None], jnp.zeros(d, x.dtype).at[axis].set(1.0), axes)
    return axes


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
