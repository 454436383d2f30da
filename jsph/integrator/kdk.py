"""Kick-drift-kick (velocity-Verlet) time stepping, one right-hand side per step.

    dt        = time_step(state)   (then clipped so that the step ends at t_stop, if given)
    v^{n+1/2} = v^n + dt/2 a^n                            (fluid block)
    x^{n+1}   = x^n + dt v^{n+1/2}                        (fluid block)
    walls     : moving blocks to x(t^{n+1}), their u(t^{n+1}), a(t^{n+1})   (integrator/motion.py)
    bodies    : V^{n+1/2}, X^{n+1}, q^{n+1}; body particles placed rigidly      (integrator/rigid.py)
    h, neighbours (Verlet skin: rebuilt only when needed)
    rho^{n+1}, p^{n+1}, a^{n+1} = scheme.rhs(x^{n+1}, v^{n+1/2}, dt)       (the scheme's stages)
    v^{n+1}   = v^{n+1/2} + dt/2 a^{n+1};  then shift and energy if the scheme produces them
    bodies    : loads F^{n+1}, T^{n+1} from the evaluation; V^{n+1} = V^{n+1/2} + dt/2 A^{n+1}
The position/velocity update is symplectic (the scheme of JAX-SPH's and SPHinXsys' KDK). The
integrator composes per-block updaters: the fluid KDK below, the wall-block motions and the rigid
bodies (``RigidBodies`` among the motions; the ``bodies`` pytree of the state, empty without one).

Factory style: ``init, step = kick_drift_kick(scheme, search, time_step, motions)``;
``step(state, params, t_stop=None) -> (state, StepInfo)`` is pure and jittable.
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp

from ..bodies import Bodies
from ..scheme.stages import BodyLoads
from .flags import blowup_bits
from .rigid import rigid_of
from .simstate import SimState, StepInfo
from .timestep import AbstractTimeStep, FixedStep


def _apply_motions(scheme, motions, p, acc, t0, t1):
    for m in motions:
        p, acc = m.apply(scheme.layout, p, acc, t0, t1)
    return p, acc


def kick_drift_kick(scheme, search, time_step: AbstractTimeStep | float, motions=()):
    """(init, step) of the KDK integrator with the time-step control ``time_step`` (a float: fixed step)."""
    if not isinstance(time_step, AbstractTimeStep):
        time_step = FixedStep(float(time_step))
    lay = scheme.layout
    f, b = lay.fluid, lay.boundary
    motions = tuple(motions)
    rigid = rigid_of(motions)
    motions = tuple(m for m in motions if m is not rigid)
    if rigid is not None and lay.n_body != rigid.initial.offset.shape[0]:
        raise ValueError(f"bodies: the layout has {lay.n_body} body rows, the RigidBodies "
                         f"{rigid.initial.offset.shape[0]} body-particle offsets")
    if rigid is not None and any(scheme.box.periodic):
        raise ValueError("bodies: rigid bodies need a box without periodic axes (body rows are not wrapped)")
    if rigid is not None and not any(isinstance(s, BodyLoads) for s in scheme.stages):
        raise ValueError("bodies: the scheme has no BodyLoads stage, so the fluid would exert no force on the "
                         "bodies; build the stages with wcsph_stages(terms, bodies=True)")

    def evaluate(p, nbrs, params, v, dt, acc):
        p, d = scheme.rhs(p, nbrs, params, v, dt, wall_acceleration=acc[b])
        return p, acc.at[f].set(d.acceleration), d

    def body_loads(bodies, p, acc, d, params):
        """Loads of the evaluation ``d`` into the bodies; body rows get the accelerations they imply."""
        bodies = rigid.with_loads(bodies, d.body_force, p.position[lay.bodies])
        return bodies, *rigid.place(lay, bodies, p, acc, params)

    def init(particles, nbrs, params, time=0.0, bodies: Bodies | None = None) -> SimState:
        dtype = particles.position.dtype
        t = jnp.asarray(time, dtype)
        particles = eqx.tree_at(lambda s: s.h, particles, scheme.smoothing_length(particles, params))
        acc = jnp.zeros_like(particles.position)
        particles, acc = _apply_motions(scheme, motions, particles, acc, t, t)
        if bodies is None:
            bodies = Bodies.empty(scheme.dim, dtype) if rigid is None else rigid.start(params)
        bodies = jax.tree_util.tree_map(lambda a: a.astype(dtype) if jnp.issubdtype(a.dtype, jnp.floating) else a,
                                        bodies)
        if rigid is not None:
            particles, acc = rigid.place(lay, bodies, particles, acc, params)
        particles, acc, d = evaluate(particles, nbrs, params, particles.velocity, None, acc)
        if rigid is not None:  # twice: the first loads set the body acceleration the wall BC of the second sees
            bodies, particles, acc = body_loads(bodies, particles, acc, d, params)
            particles, acc, d = evaluate(particles, nbrs, params, particles.velocity, None, acc)
            bodies, particles, acc = body_loads(bodies, particles, acc, d, params)
        state = SimState(particles, acc, nbrs, bodies, t, jnp.int32(0), jnp.zeros((), dtype))
        return eqx.tree_at(lambda s: s.dt, state, time_step(scheme, state, params))

    def step(state: SimState, params, t_stop=None):
        p = state.particles
        dt_control = time_step(scheme, state, params)
        dt, t_new = dt_control, state.time + dt_control
        if t_stop is not None:  # end exactly at t_stop; a step up to 0.1 % long rather than a sliver step
            t_stop = jnp.asarray(t_stop, dt.dtype)
            last = t_stop - state.time <= dt_control * (1.0 + 1e-3)
            dt = jnp.where(last, t_stop - state.time, dt_control)
            t_new = jnp.where(last, t_stop, state.time + dt)
        v_half = p.velocity.at[f].add(0.5 * dt * state.acceleration[f])
        x = scheme.box.wrap(p.position.at[f].add(dt * v_half[f]))
        p = eqx.tree_at(lambda s: (s.position, s.velocity), p, (x, v_half))
        p, acc = _apply_motions(scheme, motions, p, state.acceleration, state.time, t_new)
        bodies = state.bodies
        if rigid is not None:
            bodies = rigid.drift(rigid.kick(bodies, dt, params), dt)
            p, acc = rigid.place(lay, bodies, p, acc, params)
        p = eqx.tree_at(lambda s: s.h, p, scheme.smoothing_length(p, params))
        nbrs = search.update(p.position, p.h, state.nbrs)
        p, acc, d = evaluate(p, nbrs, params, p.velocity, dt, acc)
        p = eqx.tree_at(lambda s: s.velocity, p, p.velocity.at[f].add(0.5 * dt * acc[f]))
        if rigid is not None:
            bodies = rigid.with_loads(bodies, d.body_force, p.position[lay.bodies])
            bodies = rigid.kick(bodies, dt, params)
            p, acc = rigid.place(lay, bodies, p, acc, params)
        if scheme.produces("shift"):  # particle shifting after the step (Sun et al. 2017)
            p = eqx.tree_at(lambda s: s.position, p, scheme.box.wrap(p.position.at[f].add(d.shift)))
        if scheme.produces("energy_rate"):
            p = eqx.tree_at(lambda s: s.energy, p, p.energy.at[f].add(dt * d.energy_rate))
        new = SimState(p, acc, nbrs, bodies, t_new, state.step + 1, dt_control)
        return new, step_info(scheme, new, params, rebuilt=nbrs.n_builds != state.nbrs.n_builds, dt=dt)

    return init, step


def step_info(scheme, state: SimState, params, rebuilt=False, active=True, dt=None) -> StepInfo:
    """Diagnostics and blow-up flags of the fluid rows after a step (``dt``: the step taken)."""
    p = state.particles
    f = scheme.layout.fluid
    v = p.velocity[f]
    speed2 = jnp.sum(v * v, axis=-1)
    bad, n_bad = blowup_bits(scheme, p, params)
    return StepInfo(time=state.time, dt=state.dt if dt is None else dt, kinetic_energy=0.5 * jnp.sum(p.mass[f] * speed2),
                    max_speed=jnp.sqrt(jnp.max(speed2, initial=0.0)), bad=bad, n_bad=n_bad,
                    overflow=state.nbrs.overflow, rebuilt=jnp.asarray(rebuilt), active=jnp.asarray(active),
                    body_position=state.bodies.position, body_velocity=state.bodies.velocity,
                    body_force=state.bodies.force)
