"""The carried state of a run and the per-step diagnostics (BlackJAX's ``step(state) -> (state, info)``)."""

from __future__ import annotations

import equinox as eqx
import jax.numpy as jnp

from ..bodies import Bodies
from ..neighbors import NeighborList
from ..state import Particles


class SimState(eqx.Module):
    """What the next step needs: particles, acceleration [N, d] (fluid: a^n of the last evaluation; walls and
    bodies: their own prescribed/computed acceleration), the neighbour list, the rigid bodies (empty without
    bodies), time, step count and ``dt``, the time-step control's step of the last step (before any
    shortening to land on a stop time; ``StepInfo.dt`` is the step taken)."""

    particles: Particles
    acceleration: jnp.ndarray
    nbrs: NeighborList
    bodies: Bodies
    time: jnp.ndarray
    step: jnp.ndarray
    dt: jnp.ndarray


class StepInfo(eqx.Module):
    """Per-step diagnostics (stacked by lax.scan): time and dt after the step, fluid kinetic energy,
    maximum fluid speed, blow-up bits (``integrator.flags.BAD_*``) and the number of particles flagged,
    neighbour-overflow bits, whether the list was rebuilt, ``active`` (False for a step skipped because
    the run had already reached its stop time), and the rigid bodies' position, velocity and hydrodynamic
    force [B, d] after the step (zero-length without bodies): the per-step load history of a rollout."""

    time: jnp.ndarray
    dt: jnp.ndarray
    kinetic_energy: jnp.ndarray
    max_speed: jnp.ndarray
    bad: jnp.ndarray
    n_bad: jnp.ndarray
    overflow: jnp.ndarray
    rebuilt: jnp.ndarray
    active: jnp.ndarray
    body_position: jnp.ndarray
    body_velocity: jnp.ndarray
    body_force: jnp.ndarray

    @classmethod
    def skipped(cls, state: SimState) -> "StepInfo":
        """The info of a step not taken (the run had reached its stop time): nothing changed."""
        zero = jnp.zeros((), state.particles.position.dtype)
        return cls(time=state.time, dt=jnp.zeros_like(state.dt), kinetic_energy=zero, max_speed=zero,
                   bad=jnp.int32(0), n_bad=jnp.int32(0), overflow=state.nbrs.overflow, rebuilt=jnp.asarray(False),
                   active=jnp.asarray(False), body_position=state.bodies.position,
                   body_velocity=state.bodies.velocity, body_force=state.bodies.force)
