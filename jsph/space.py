"""Simulation box: bounds and per-axis periodicity, with minimum-image displacements.

jax-md's ``space.periodic`` wraps every axis; SPH scenes mix periodic and walled axes
(Poiseuille: periodic in x, walls in y), and importing jax-md costs ~10 s, so the box keeps
its own two-line minimum image here. jax-md is used where it fits (its cell list is the
constant-h peer in ``experiments/bench_nnps.py``).
"""

from __future__ import annotations

import equinox as eqx
import jax.numpy as jnp
import numpy as np


class Box(eqx.Module):
    """Axis-aligned box ``[lo, hi]`` in ``dim`` dimensions.

    ``periodic[a]`` makes axis a periodic with period ``hi[a] - lo[a]``; non-periodic axes are
    open (walls are particles). Bounds are static Python floats so they never trace.
    """

    lo: tuple[float, ...] = eqx.field(static=True)
    hi: tuple[float, ...] = eqx.field(static=True)
    periodic: tuple[bool, ...] = eqx.field(static=True)

    def __init__(self, lo, hi, periodic=None):
        lo = tuple(float(v) for v in np.ravel(lo))
        hi = tuple(float(v) for v in np.ravel(hi))
        if len(lo) != len(hi) or len(lo) not in (1, 2, 3):
            raise ValueError(f"box: lo and hi must have the same length 1..3, got {lo}, {hi}")
        if any(h <= l for l, h in zip(lo, hi)):
            raise ValueError(f"box: need hi > lo on every axis, got lo={lo}, hi={hi}")
        periodic = (False,) * len(lo) if periodic is None else tuple(bool(p) for p in periodic)
        if len(periodic) != len(lo):
            raise ValueError(f"box: periodic must have {len(lo)} entries, got {periodic}")
        self.lo, self.hi, self.periodic = lo, hi, periodic

    @property
    def dim(self) -> int:
        return len(self.lo)

    @property
    def length(self) -> np.ndarray:
        return np.array(self.hi) - np.array(self.lo)

    @property
    def any_periodic(self) -> bool:
        return any(self.periodic)

    def displacement(self, xi, xj):
        """x_i - x_j with the minimum image on periodic axes; shapes broadcast over [..., dim]."""
        d = xi - xj
        if not self.any_periodic:
            return d
        L = jnp.asarray(self.length, d.dtype)
        wrapped = d - L * jnp.round(d / L)
        return jnp.where(jnp.asarray(self.periodic), wrapped, d)

    def wrap(self, x):
        """Map positions back into the box on periodic axes ([N, dim] -> [N, dim])."""
        if not self.any_periodic:
            return x
        lo = jnp.asarray(self.lo, x.dtype)
        L = jnp.asarray(self.length, x.dtype)
        wrapped = lo + jnp.mod(x - lo, L)
        return jnp.where(jnp.asarray(self.periodic), wrapped, x)
