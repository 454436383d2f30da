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

Per neighbouring phase (multiphase scenes, ``WallBoundary(per_phase=True)``; issue 10): the sums above are
taken over the fluid neighbours of each material m separately, so that a wall particle has one state per
phase, p_w^m (the extrapolation of phase m's own pressure, with its own density in the hydrostatic term),
rho_w^m = EOS_m^-1(p_w^m), the mass rho0_m V_w (V_w the wall particle's own volume) and phase m's sound
speed; a fluid particle of material m then sees a wall particle as a particle of its own phase
(``phase_wall_view``; its viscosity mu_m too). Summed over all phases together, a wall row next to the
interface mixes the light phase's pressures into the heavy phase's extrapolation without the heavy density's
hydrostatic correction (an error of order (rho_heavy - rho_light) g h at the contact line), and a light
particle at a no-slip wall met the liquid's viscosity in the pair mean. Where a wall row has no neighbour
of phase m, no particle of phase m sees it (the lists are symmetric): its combined state stands in.
"""

from __future__ import annotations

import equinox as eqx
import jax.numpy as jnp


#: auxiliary field [N, d]: the axes along which each particle's pressure pushes its neighbours (see above)
WALL_PUSH_AXES = "wall_push_axes"
#: auxiliary field [N, M, 3]: per wall/body row and material m, (rho_w^m, p_w^m, c_w^m) (see above)
WALL_PHASE = "wall_phase"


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


def phase_wall_sums(pi, pj, g, n_materials: int):
    """``wall_sums`` split by the material of j: (W [M], p W [M], rho x W [M, d]) and v W [d] (all phases);
    added up over M they are ``wall_sums``."""
    w = g.w * pj.fluid * (pj.material == jnp.arange(n_materials)).astype(g.w.dtype)
    return w, pj.p * w, (pj.rho * w)[:, None] * g.dx, pj.v * (g.w * pj.fluid)


def phase_wall_pressure(sums, gravity, wall_acceleration, p_combined):
    """p_w^m [n_rows, M] from ``phase_wall_sums`` (the combined p_w where a row has no neighbour of phase m)."""
    sw, spw, srxw = sums
    has = sw > 0
    head = jnp.sum((gravity - wall_acceleration)[:, None, :] * srxw, axis=-1)
    return jnp.where(has, (spw + head) / jnp.where(has, sw, 1.0), p_combined[:, None])


def phase_wall_view(pi, pj, params):
    """Neighbour j as fluid row i's phase sees it: a wall/body row with per-phase states (``WALL_PHASE``)
    takes phase m = material of i's density, pressure, mass, sound speed and viscosity (its material index and
    velocities stay, so the same-phase masks and the wall's ghost velocity are unchanged)."""
    table = pj.aux.get(WALL_PHASE)
    if table is None:
        return pj
    wall = (pj.fluid == 0) & (pj.m > 0)  # the padded dummy row has no mass
    k = pi.material
    rho, p, c = (jnp.where(wall, table[k, col], old) for col, old in enumerate((pj.rho, pj.p, pj.c)))
    m = jnp.where(wall, params.rho0[k] * pj.m / pj.rho0, pj.m)  # rho0_k V_w (V_w = m_w / rho0_w: its own volume)
    mu = jnp.where(wall, params.viscosity[k], pj.mu)
    return eqx.tree_at(lambda v: (v.rho, v.p, v.m, v.c, v.mu), pj, (rho, p, m, c, mu))


def wall_state(sums, gravity, wall_acceleration, wall_velocity, no_slip: bool, p_background=0.0):
    """Combine the sums into (p_w, v_ghost) for every wall row (p_background where no fluid is near)."""
    sw, spw, srxw, svw = sums
    has = sw > 0
    safe = jnp.where(has, sw, 1.0)
    p = jnp.where(has, (spw + jnp.sum((gravity - wall_acceleration) * srxw, axis=-1)) / safe, p_background)
    vtilde = jnp.where(has[:, None], svw / safe[:, None], wall_velocity)
    v_ghost = 2.0 * wall_velocity - vtilde if no_slip else wall_velocity
    return p, v_ghost
