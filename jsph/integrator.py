"""Kick-drift-kick (velocity-Verlet) time stepping, one right-hand side per step.

    v^{n+1/2} = v^n + dt/2 a^n
    x^{n+1}   = x^n + dt v^{n+1/2}                      (fluid only; walls are fixed)
    rho^{n+1} = rho^n + dt D(x^{n+1}, v^{n+1/2}, rho^n)  (continuity + delta-SPH)
    p^{n+1}   = EOS(rho^{n+1});  walls extrapolated (Adami et al. 2012)
    a^{n+1}   = F(x^{n+1}, v^{n+1/2}, rho^{n+1}, p^{n+1})
    v^{n+1}   = v^{n+1/2} + dt/2 a^{n+1}
The position/velocity update is symplectic (the scheme of JAX-SPH's and SPHinXsys' KDK);
neighbours are updated after the drift (Verlet skin: rebuilt only when needed).

Factory style: ``init, step = kick_drift_kick(scheme, search, dt)``;
``step(state, params) -> (state, StepInfo)`` is pure and jittable.
"""

from __future__ import annotations

import equinox as eqx
import jax.numpy as jnp

from .neighbors import AbstractNeighborSearch, NeighborList
from .params import Params
from .scheme import WCSPH
from .state import Particles

#: bits of StepInfo.bad (blow-up detection)
BAD_NONFINITE, BAD_OUTSIDE, BAD_DENSITY = 1, 2, 4
BAD_NAMES = {BAD_NONFINITE: "non-finite values", BAD_OUTSIDE: "particles left the domain",
             BAD_DENSITY: "density outside [0.5, 2] rho0"}


class SimState(eqx.Module):
    """What the next step needs: particles, a^n [N, d], the neighbour list, time, step count."""

    particles: Particles
    acceleration: jnp.ndarray
    nbrs: NeighborList
    time: jnp.ndarray
    step: jnp.ndarray


class StepInfo(eqx.Module):
    """Per-step diagnostics (stacked by lax.scan)."""

    time: jnp.ndarray
    kinetic_energy: jnp.ndarray
    max_speed: jnp.ndarray
    bad: jnp.ndarray  # bitmask BAD_*
    n_bad: jnp.ndarray  # particles flagged
    overflow: jnp.ndarray  # neighbour-list overflow bits
    rebuilt: jnp.ndarray  # neighbour list rebuilt this step


def evaluate(scheme: WCSPH, p: Particles, nbrs: NeighborList, params: Params, v, dt=None):
    """One RHS evaluation at positions ``p.position`` with fluid velocity ``v``.

    Returns (particles with updated density and pressure; acceleration [N, d]; energy rate
    [n_fluid] or None; particle-shifting displacement [n_fluid, d] or None). If ``dt`` is given the fluid density is advanced by
    dt * D first (the KDK step); with dt = None the density is left as is (used at init).
    """
    nf, nw = scheme.n_fluid, scheme.n_wall
    n = p.n
    h = p.h
    pressure = p.pressure.at[:nf].set(scheme.fluid_pressure(p.density[:nf], p.material[:nf], params))
    view = scheme.view(p, params, pressure, v, v)
    geom = scheme.geometry(p.position, h, nbrs.idx, 0, nf)
    density = p.density
    if dt is not None:
        drho = scheme.density_rate(view, geom, params)
        density = density.at[:nf].add(dt * drho)
        pressure = pressure.at[:nf].set(scheme.fluid_pressure(density[:nf], p.material[:nf], params))
    p = eqx.tree_at(lambda s: (s.density, s.pressure), p, (density, pressure))
    v_visc = v
    if nw > 0:
        view = scheme.view(p, params, pressure, v, v)
        geom_w = scheme.geometry(p.position, h, nbrs.idx, nf, nf + nw)
        mat_w = p.material[nf:nf + nw]
        p_w, v_ghost = scheme.wall_update(view, geom_w, params, v[nf:nf + nw], params.background_pressure[mat_w])
        rho_w = scheme.eos.density(p_w, params.rho0[mat_w], params.c0[mat_w], params.gamma[mat_w],
                                   params.background_pressure[mat_w])
        pressure = pressure.at[nf:nf + nw].set(p_w)
        density = density.at[nf:nf + nw].set(rho_w)
        p = eqx.tree_at(lambda s: (s.density, s.pressure), p, (density, pressure))
        v_visc = v.at[nf:nf + nw].set(v_ghost)
    view = scheme.view(p, params, pressure, v, v_visc)
    acc_f = scheme.acceleration(view, geom, params)
    acc = jnp.zeros((n, p.dim), v.dtype).at[:nf].set(acc_f)
    de = scheme.energy_rate(view, geom, params) if scheme.energy else None
    shift = scheme.shift(view, geom, h, p.spacing, params) if scheme.shifting else None
    return p, acc, de, shift


def kick_drift_kick(scheme: WCSPH, search: AbstractNeighborSearch, dt: float):
    """(init, step) for the KDK integrator with a fixed time step ``dt``."""
    nf = scheme.n_fluid

    def init(particles: Particles, nbrs: NeighborList, params: Params, time=0.0) -> SimState:
        h = scheme.smoothing_length(particles, params)
        particles = eqx.tree_at(lambda s: s.h, particles, h)
        particles, acc, _, _ = evaluate(scheme, particles, nbrs, params, particles.velocity)
        dtype = particles.position.dtype
        return SimState(particles, acc, nbrs, jnp.asarray(time, dtype), jnp.int32(0))

    def step(state: SimState, params: Params):
        p = state.particles
        dt_ = jnp.asarray(dt, p.position.dtype)
        v_half = p.velocity.at[:nf].add(0.5 * dt_ * state.acceleration[:nf])
        x = p.position.at[:nf].add(dt_ * v_half[:nf])
        x = scheme.box.wrap(x)
        p = eqx.tree_at(lambda s: s.position, p, x)
        h = scheme.smoothing_length(p, params)
        p = eqx.tree_at(lambda s: s.h, p, h)
        nbrs = search.update(x, h, state.nbrs)
        p, acc, de, shift = evaluate(scheme, p, nbrs, params, v_half, dt_)
        v = v_half.at[:nf].add(0.5 * dt_ * acc[:nf])
        p = eqx.tree_at(lambda s: s.velocity, p, v)
        if shift is not None:  # particle shifting after the step (Sun et al. 2017)
            p = eqx.tree_at(lambda s: s.position, p, scheme.box.wrap(p.position.at[:nf].add(shift)))
        if de is not None:
            p = eqx.tree_at(lambda s: s.energy, p, p.energy.at[:nf].add(dt_ * de))
        new = SimState(p, acc, nbrs, state.time + dt_, state.step + 1)
        return new, step_info(scheme, new, params, rebuilt=nbrs.n_builds != state.nbrs.n_builds)

    return init, step


def step_info(scheme: WCSPH, state: SimState, params: Params, rebuilt=False) -> StepInfo:
    """Diagnostics and blow-up flags of the fluid particles."""
    nf = scheme.n_fluid
    p = state.particles
    x, v, rho = p.position[:nf], p.velocity[:nf], p.density[:nf]
    speed2 = jnp.sum(v * v, axis=-1)
    ke = 0.5 * jnp.sum(p.mass[:nf] * speed2)
    finite = jnp.all(jnp.isfinite(x), axis=-1) & jnp.all(jnp.isfinite(v), axis=-1) & jnp.isfinite(rho)
    lo = jnp.asarray(scheme.box.lo, x.dtype)
    hi = jnp.asarray(scheme.box.hi, x.dtype)
    inside = jnp.all((x >= lo) & (x <= hi), axis=-1)
    ratio = rho / params.rho0[p.material[:nf]]
    sane = (ratio > 0.5) & (ratio < 2.0)
    bad = (jnp.where(jnp.any(~finite), BAD_NONFINITE, 0) | jnp.where(jnp.any(~inside & finite), BAD_OUTSIDE, 0)
           | jnp.where(jnp.any(~sane & finite), BAD_DENSITY, 0))
    n_bad = jnp.sum(~finite | ~inside | ~sane)
    return StepInfo(time=state.time, kinetic_energy=ke, max_speed=jnp.sqrt(jnp.max(speed2, initial=0.0)),
                    bad=bad.astype(jnp.int32), n_bad=n_bad.astype(jnp.int32), overflow=state.nbrs.overflow,
                    rebuilt=jnp.asarray(rebuilt))
