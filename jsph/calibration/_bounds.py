"""Keeping fitted parameters in their valid ranges by a smooth reparametrisation.

A bounded leaf x in (lo, hi) is optimised as an unconstrained z with
    x = lo + (hi - lo) * sigmoid(z),     z = logit((x - lo) / (hi - lo)),
so every optimiser step gives a valid x and the gradient stays smooth (no projection kinks).
A leaf bounded below only, (lo, inf), uses x = lo + softplus(z).
"""

from __future__ import annotations

import math

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

#: default valid ranges of the Params leaves that may be fitted (min, max); None = unbounded above
DEFAULT_BOUNDS: dict[str, tuple[float, float | None]] = {
    "h_ratio": (0.9, 2.0),
    "alpha": (0.0, 2.0),
    "beta": (0.0, 4.0),
    "c0": (1e-6, None),
    "viscosity": (0.0, None),
    "delta": (0.0, 1.0),
    "shifting": (0.0, 1.0),
    "surface_tension": (0.0, None),
    "background_pressure": (0.0, None),
}

#: leaves whose default range is relative to the scene's value x0: (x0 min / 4, x0 max * 4), so a
#: sigmoid step moves them by a similar fraction whatever their scale (kg of a capsule or of a wedge strip)
RELATIVE_BOUNDS: dict[str, tuple[float, float]] = {"body_mass": (0.25, 4.0)}


class Bounds(eqx.Module):
    """Interval (lo, hi) of one leaf; hi = inf means bounded below only."""

    lo: float = eqx.field(static=True)
    hi: float = eqx.field(static=True)

    def __check_init__(self):
        if not (math.isfinite(self.lo) and self.hi > self.lo):
            raise ValueError(f"bounds: need a finite lo < hi, got ({self.lo}, {self.hi})")

    @property
    def finite(self) -> bool:
        return math.isfinite(self.hi)

    def to_constrained(self, z):
        if self.finite:
            return self.lo + (self.hi - self.lo) * jax.nn.sigmoid(z)
        return self.lo + jax.nn.softplus(z)

    def to_unconstrained(self, x):
        x = np.asarray(x, np.float64)
        if np.any(x <= self.lo) or np.any(x >= self.hi):
            raise ValueError(f"initial value {x} is outside the open interval ({self.lo}, {self.hi})")
        if self.finite:
            s = (x - self.lo) / (self.hi - self.lo)
            return np.log(s) - np.log1p(-s)
        y = x - self.lo
        return y + np.log(-np.expm1(-y))  # inverse softplus

    def clip_inside(self, x, margin: float = 1e-3):
        """x moved strictly inside the interval (for a start value on the boundary)."""
        width = (self.hi - self.lo) if self.finite else max(abs(self.lo), 1.0)
        hi = self.hi - margin * width if self.finite else np.inf
        return np.clip(np.asarray(x, np.float64), self.lo + margin * width, hi)


def resolve_bounds(names, given: dict | None) -> dict[str, Bounds]:
    """Bounds for each fitted name: ``given[name]`` (lo, hi) or DEFAULT_BOUNDS."""
    given = dict(given or {})
    out = {}
    for name in names:
        if name in given:
            lo, hi = given.pop(name)
        elif name in DEFAULT_BOUNDS:
            lo, hi = DEFAULT_BOUNDS[name]
        else:
            raise ValueError(f"--param {name}: no default range; give bounds, e.g. bounds={{{name!r}: (lo, hi)}}")
        out[name] = Bounds(float(lo), float("inf") if hi is None else float(hi))
    if given:
        raise ValueError(f"bounds: given for parameters that are not fitted: {', '.join(sorted(given))}")
    return out


def as_array(value, like):
    return jnp.asarray(value, like.dtype).reshape(like.shape)
