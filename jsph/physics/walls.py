"""Generalised wall boundary condition (Adami, Hu & Adams 2012, eqs. 22-28).

For a wall (dummy) particle w, sums over its fluid neighbours f:
    p_w = [sum_f p_f W_wf + (g - a_w) . sum_f rho_f x_wf W_wf] / sum_f W_wf,
    vtilde_w = sum_f v_f W_wf / sum_f W_wf,    v_ghost = 2 v_w - vtilde_w   (no-slip),
    rho_w = EOS^-1(p_w).
A wall with no fluid neighbour gets the background pressure and the wall velocity. Free-slip uses v_ghost = v_w.

Free-slip side walls (``scheme.stages.WallBoundary(free_slip=..., inner=...)``) also push the fluid with the
uniform-pressure part of their force along their normal only: the stage writes the auxiliary field
``wall_push_axes`` [N, d] (1 on the axes along which a particle's uniform pressure acts on its neighbours:
every axis for fluid and bottom/top rows, the wall's normal axis alone for a side-wall row and its corner
blocks with the bottom/top, none for the edge blocks where two side walls meet; ``side_wall_axes``), and the
pressure terms drop the uniform-pressure part of neighbour j's pair force (the formula with p_j = p_i) on the
other axes (``push_axes``). A continuum free-slip wall exerts normal stress only; the dummy particles'
pressure has a tangential part from their lattice (a particle sliding past them is pushed to and fro), which
at the hydrostatic pressure of the Hysing box held the flow along the side walls back (docs/multiphase.md).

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


def push_axes(pj, force, uniform):
    """Neighbour j's pair force ``force`` [d] on i without its uniform-pressure part ``uniform`` [d] (the same
    pair formula with p_j = p_i) on the axes along which j does not push (tangential to a free-slip side wall;
    ``force`` unchanged when no stage wrote ``wall_push_axes``). What stays along those axes is the pressure
    difference's part, p_j - p_i: the wall's share of the fluid's own pressure gradient (the hydrostatic
    line continued into the wall), which the fluid rows alone would give only from the part of the kernel
    support inside the fluid; the uniform part is what pushes a particle sliding past the dummy lattice to
    and fro."""
    axes = pj.aux.get(WALL_PUSH_AXES)
    return force if axes is None else force - uniform * (1.0 - axes)


def side_wall_axes(x, n_fluid: int, free_slip, inner):
    """[N, d] ``wall_push_axes``: a wall row outside the inner box ``inner`` = (lo, hi) on a free-slip axis b
    pushes along b alone, one outside on two free-slip axes (the edge or corner block where two side walls
    meet) along none; every other row (fluid, bottom/top, their corners with no free-slip axis) along every
    axis. Why the corner blocks: for a fluid particle near the edge x = 0, y = 0 the rows beyond x = 0
    (side wall and corner block together) fill a half-space symmetric in y about the particle, so their y
    forces cancel; dropping the side wall's y part must drop the corner block's as well, or a uniform
    pressure pushes the particle along the other wall (measured: 0.28 m/s along the vertical edges of the
    3D bubble box at rest, 0.12 m/s at the 2D box's bottom corners)."""
    n, d = x.shape
    lo, hi = (jnp.asarray(v, x.dtype) for v in inner)
    outside = (x < lo) | (x > hi)  # [N, d]
    wall = jnp.arange(n) >= n_fluid
    axes = jnp.ones((n, d), x.dtype)
    for axis in sorted({int(r[0]) for r in free_slip}):
        side = wall & outside[:, axis]
        axes = jnp.where(side[:, None], axes * jnp.zeros(d, x.dtype).at[axis].set(1.0), axes)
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
