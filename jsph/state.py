"""Particle state: a frozen pytree of per-particle arrays.

Every scene carries the full set of fields from the start (per-particle ``h``, ``mass``,
``spacing``, ``material`` and ``kind``), so variable smoothing length, multiphase and rigid
bodies use the same state without changes.
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

#: particle kinds (HDF5 ``/particles/kind``)
FLUID, WALL, BODY = 0, 1, 2
KIND_NAMES = {FLUID: "fluid", WALL: "wall", BODY: "body"}


class Particles(eqx.Module):
    """Per-particle fields, N particles in ``dim`` dimensions.

    position [N, d], velocity [N, d], density [N], pressure [N] (from the EOS for fluid,
    extrapolated for walls), energy [N] (specific internal energy, zeros unless the scheme
    evolves it), mass [N], spacing [N] (the particle's own dx = area^(1/2) or volume^(1/3),
    Shi et al. 2017), h [N] (smoothing length), material [N] int32 (index into per-material
    parameters), kind [N] int32 (FLUID, WALL, BODY).
    """

    position: jnp.ndarray
    velocity: jnp.ndarray
    density: jnp.ndarray
    pressure: jnp.ndarray
    energy: jnp.ndarray
    mass: jnp.ndarray
    spacing: jnp.ndarray
    h: jnp.ndarray
    material: jnp.ndarray
    kind: jnp.ndarray

    @property
    def n(self) -> int:
        return self.position.shape[0]

    @property
    def dim(self) -> int:
        return self.position.shape[1]

    @property
    def is_fluid(self):
        return self.kind == FLUID

    @classmethod
    def create(cls, position, *, spacing, density, mass=None, velocity=None, h=None, material=None,
               kind=None, energy=None, h_ratio=1.23, dtype=jnp.float32) -> "Particles":
        """Build particles from NumPy-like inputs; missing fields get defaults.

        mass defaults to density * spacing^d (mass proportional to the particle's own area or
        volume, Shi et al. 2017); h defaults to h_ratio * spacing.
        """
        position = np.asarray(position, dtype=np.float64)
        n, dim = position.shape
        spacing = np.broadcast_to(np.asarray(spacing, np.float64), (n,))
        density = np.broadcast_to(np.asarray(density, np.float64), (n,))
        mass = density * spacing**dim if mass is None else np.broadcast_to(np.asarray(mass, np.float64), (n,))
        velocity = np.zeros((n, dim)) if velocity is None else np.asarray(velocity, np.float64)
        h = h_ratio * spacing if h is None else np.broadcast_to(np.asarray(h, np.float64), (n,))
        material = np.zeros(n, np.int32) if material is None else np.broadcast_to(np.asarray(material), (n,))
        kind = np.full(n, FLUID, np.int32) if kind is None else np.broadcast_to(np.asarray(kind), (n,))
        energy = np.zeros(n) if energy is None else np.broadcast_to(np.asarray(energy, np.float64), (n,))
        f = lambda a: jnp.asarray(a, dtype)  # noqa: E731
        return cls(position=f(position), velocity=f(velocity), density=f(density), pressure=f(np.zeros(n)),
                   energy=f(energy), mass=f(mass), spacing=f(spacing), h=f(h),
                   material=jnp.asarray(material, jnp.int32), kind=jnp.asarray(kind, jnp.int32))

    def astype(self, dtype) -> "Particles":
        """Cast the floating fields to ``dtype`` (float32 or float64)."""
        def cast(x):
            return x.astype(dtype) if jnp.issubdtype(x.dtype, jnp.floating) else x
        return jax.tree_util.tree_map(cast, self)


def fluid_kinetic_energy(mass, velocity, n_fluid: int):
    """0.5 sum_i m_i |v_i|^2 over the first ``n_fluid`` rows (the fluid block)."""
    return 0.5 * jnp.sum(mass[:n_fluid] * jnp.sum(velocity[:n_fluid] ** 2, axis=-1))
