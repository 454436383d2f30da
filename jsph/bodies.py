"""Rigid bodies carried in the simulation state (a pytree; empty for scenes without bodies).

Body particles are the rows of ``Layout.bodies``; each belongs to one body (``particle_body``)
and keeps its body-frame offset from the body's centre of mass (``offset``). The rigid-body
updater of the integrator moves them; until a scene has bodies every array has a zero-length
body axis, so the state has one structure for every scene.

Orientation: an angle [B, 1] in 2D, a unit quaternion (w, x, y, z) [B, 4] in 3D; angular velocity
[B, 1] in 2D (about z), [B, 3] in 3D; inertia [B, 1, 1] in 2D, [B, 3, 3] in 3D (body frame).
"""

from __future__ import annotations

import equinox as eqx
import jax.numpy as jnp


def rotation_dofs(dim: int) -> tuple[int, int]:
    """(orientation size, angular-velocity size) for 2D or 3D."""
    return (1, 1) if dim == 2 else (4, 3)


class Bodies(eqx.Module):
    """B rigid bodies: position [B, d] (centre of mass), velocity [B, d], orientation, angular_velocity,
    mass [B], inertia, and per body particle: offset [n_body, d] (body frame), particle_body [n_body] int32."""

    position: jnp.ndarray
    velocity: jnp.ndarray
    orientation: jnp.ndarray
    angular_velocity: jnp.ndarray
    mass: jnp.ndarray
    inertia: jnp.ndarray
    offset: jnp.ndarray
    particle_body: jnp.ndarray

    @property
    def n(self) -> int:
        return self.position.shape[0]

    @classmethod
    def empty(cls, dim: int, dtype=jnp.float32) -> "Bodies":
        n_or, n_om = rotation_dofs(dim)
        n_in = 1 if dim == 2 else 3
        z = lambda *s: jnp.zeros(s, dtype)  # noqa: E731
        return cls(position=z(0, dim), velocity=z(0, dim), orientation=z(0, n_or), angular_velocity=z(0, n_om),
                   mass=z(0), inertia=z(0, n_in, n_in), offset=z(0, dim), particle_body=jnp.zeros(0, jnp.int32))
