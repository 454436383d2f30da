"""What a pair term sees of one particle (gathered per pair before the lifted sum)."""

from __future__ import annotations

import equinox as eqx
import jax.numpy as jnp


class ParticleView(eqx.Module):
    """Per-particle quantities used by the pair terms (leaves [N] or [N, d]).

    rho density, p pressure, v velocity (walls: their own velocity, used by continuity),
    v_visc velocity seen by viscous terms (walls: the no-slip ghost velocity of Adami et al.
    2012), m mass, c sound speed, mu dynamic viscosity, rho0 reference density,
    fluid 1.0 for fluid particles and 0.0 otherwise, e specific internal energy.
    """

    rho: jnp.ndarray
    p: jnp.ndarray
    v: jnp.ndarray
    v_visc: jnp.ndarray
    m: jnp.ndarray
    c: jnp.ndarray
    mu: jnp.ndarray
    rho0: jnp.ndarray
    fluid: jnp.ndarray

    def pad(self) -> "ParticleView":
        """Append one dummy particle (index N) with harmless values (rho = 1, everything else 0)."""
        import jax

        def pad_leaf(name, a):
            fill = jnp.ones_like(a[:1]) if name in ("rho", "rho0") else jnp.zeros_like(a[:1])
            return jnp.concatenate([a, fill], axis=0)

        return type(self)(**{k: pad_leaf(k, getattr(self, k)) for k in self.__dataclass_fields__})
