"""What a pair term sees of one particle (gathered per pair before the lifted sum)."""

from __future__ import annotations


import equinox as eqx
import jax
import jax.numpy as jnp

#: leaves padded with 1 in the dummy row (divisors)
_ONE_PADDED = ("rho", "rho0", "w_dx")


class ParticleView(eqx.Module):
    """Per-particle quantities used by the pair terms (leaves [N] or [N, d]).

    rho density, p pressure, v velocity (walls: their own velocity, used by continuity),
    v_visc velocity seen by viscous terms (walls: the no-slip ghost velocity of Adami et al.
    2012), m mass, c sound speed, mu dynamic viscosity, rho0 reference density,
    fluid 1.0 for fluid particles and 0.0 otherwise, material int32, h smoothing length,
    w_dx = W(dx_i, h_i) with dx_i = h_i / (h/dx)_i the spacing implied by h (shifting's
    normalisation), aux: named per-particle fields produced by earlier stages (e.g. a normal).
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
    material: jnp.ndarray
    h: jnp.ndarray
    w_dx: jnp.ndarray
    aux: dict = eqx.field(default_factory=dict)

    def pad(self) -> "ParticleView":
        """Append one dummy particle (index N) with harmless values (rho = 1, everything else 0)."""
        def pad_leaf(path, a):
            name = getattr(path[0], "name", "")
            fill = jnp.ones_like(a[:1]) if name in _ONE_PADDED else jnp.zeros_like(a[:1])
            return jnp.concatenate([a, fill], axis=0)

        return jax.tree_util.tree_map_with_path(pad_leaf, self)

    def rows(self, rows: slice) -> "ParticleView":
        """The view of rows ``rows`` (every leaf sliced on its first axis)."""
        return jax.tree_util.tree_map(lambda a: a[rows], self)
