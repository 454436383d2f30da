"""What one right-hand-side evaluation carries from stage to stage.

``Derivatives`` is the typed result of ``Scheme.rhs``: the time derivatives (and the shifting
displacement) of the fluid rows. ``Context`` is the working state passed through the stages of
one evaluation: the particles as updated so far (density, pressure), the velocities that the pair
terms see, the pair geometry of each row block (computed once), the derivatives accumulated so
far and the auxiliary per-particle fields produced by earlier stages.
"""

from __future__ import annotations

import dataclasses

import equinox as eqx
import jax.numpy as jnp

from ..physics.pairs import PairGeometry
from ..state import Particles

#: Derivatives fields a pair term may produce (anything else is an auxiliary field)
DERIVATIVE_FIELDS = ("density_rate", "acceleration", "energy_rate", "shift")


class Derivatives(eqx.Module):
    """Per fluid row: density_rate [n_fluid], acceleration [n_fluid, d] (pair terms + body force),
    energy_rate [n_fluid], shift [n_fluid, d] (particle-shifting displacement; zero unless a term
    produces it); per body row: body_force [n_body, d], the force of the fluid on each body particle
    (``scheme.stages.BodyLoads``; zero-length without bodies)."""

    density_rate: jnp.ndarray
    acceleration: jnp.ndarray
    energy_rate: jnp.ndarray
    shift: jnp.ndarray
    body_force: jnp.ndarray

    @classmethod
    def zeros(cls, n_fluid: int, dim: int, dtype, n_body: int = 0) -> "Derivatives":
        return cls(density_rate=jnp.zeros(n_fluid, dtype), acceleration=jnp.zeros((n_fluid, dim), dtype),
                   energy_rate=jnp.zeros(n_fluid, dtype), shift=jnp.zeros((n_fluid, dim), dtype),
                   body_force=jnp.zeros((n_body, dim), dtype))

    def add(self, name: str, value) -> "Derivatives":
        return eqx.tree_at(lambda d: getattr(d, name), self, getattr(self, name) + value)


class Context(eqx.Module):
    """particles (density/pressure updated by the stages), v [N, d] (fluid: the KDK half-step
    velocity; walls: their own), v_visc [N, d] (walls: the ghost velocity once the wall stage ran),
    wall_acceleration [n_boundary, d], dt (None at initialisation: no density update),
    geometry (PairGeometry per row block name), derivatives, aux (name -> [N, ...] field)."""

    particles: Particles
    v: jnp.ndarray
    v_visc: jnp.ndarray
    wall_acceleration: jnp.ndarray
    dt: jnp.ndarray | None
    geometry: dict[str, PairGeometry]
    derivatives: Derivatives
    aux: dict = eqx.field(default_factory=dict)

    def replace(self, **changes) -> "Context":
        return dataclasses.replace(self, **changes)
