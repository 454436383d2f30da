"""Time-step control: a fixed step, or one that adapts to the state every step.

AdaptiveStep takes the smallest of the usual limits over the fluid rows (and the wall/body rows for
the acoustic limit, so a fast body shortens the step):

    acoustic   dt_c = C_cfl   min_i h_i / (c_i + |v_i|)             (Monaghan 1992; c_i from the EOS)
    viscous    dt_v = C_visc  min_i h_i^2 rho_i / mu_i               (Morris et al. 1997)
    force      dt_f = C_force min_i sqrt(h_i / |a_i|)                (Monaghan 1992; a_i the last acceleration)
    surface    dt_s = C_st    min_i sqrt(rho_i h_i^3 / (2 pi sigma)) (Brackbill et al. 1992; sigma > 0 only)
    dt = min(dt_c, dt_v, dt_f, dt_s, dt_max)

with C_cfl = 0.25, C_visc = 0.125, C_force = 0.25, C_st = 0.25 by default. Gradients: with
``differentiable=True`` (default) d dt / d params flows through the min (a piecewise-smooth function:
the gradient follows the particle that sets the limit), so a rollout's gradient matches finite
differences of the same rollout; ``differentiable=False`` applies ``stop_gradient`` to dt (the
gradient then holds the step sequence fixed and differs from finite differences by the dt
sensitivity). ``FixedStep`` is bit-reproducible and independent of the parameters.
"""

from __future__ import annotations

import abc
import math

import equinox as eqx
import jax
import jax.numpy as jnp


class AbstractTimeStep(eqx.Module):
    """``time_step(scheme, state, params) -> dt`` (a scalar of the state's float dtype)."""

    @abc.abstractmethod
    def __call__(self, scheme, state, params):
        ...


class FixedStep(AbstractTimeStep):
    """dt = ``dt`` every step."""

    dt: float = eqx.field(static=True)

    def __check_init__(self):
        if not (self.dt > 0 and math.isfinite(self.dt)):
            raise ValueError(f"dt: must be a finite number > 0, got {self.dt!r}")

    def __call__(self, scheme, state, params):
        return jnp.asarray(self.dt, state.particles.position.dtype)


def _safe_norm(v):
    s = jnp.sum(v * v, axis=-1)
    return jnp.where(s > 0, jnp.sqrt(jnp.where(s > 0, s, 1.0)), 0.0)


def _min(a):
    return jnp.min(a, initial=jnp.inf)


class AdaptiveStep(AbstractTimeStep):
    """The limits of the module docstring; ``dt_max`` caps the step (inf: no cap)."""

    cfl: float = eqx.field(static=True, default=0.25)
    viscous: float = eqx.field(static=True, default=0.125)
    force: float = eqx.field(static=True, default=0.25)
    surface_tension: float = eqx.field(static=True, default=0.25)
    dt_max: float = eqx.field(static=True, default=math.inf)
    differentiable: bool = eqx.field(static=True, default=True)

    def __check_init__(self):
        for name in ("cfl", "viscous", "force", "surface_tension"):
            v = getattr(self, name)
            if not (0 < v <= 1):
                raise ValueError(f"{name}: must be in (0, 1], got {v!r}")
        if not self.dt_max > 0:
            raise ValueError(f"dt_max: must be > 0, got {self.dt_max!r}")

    def limits(self, scheme, state, params) -> dict:
        """Each limit as a scalar (diagnostics; ``__call__`` takes their minimum)."""
        lay = scheme.layout
        p = state.particles
        f = lay.fluid
        h, rho, mat = p.h[f], p.density[f], p.material[f]
        c = scheme.sound_speed(rho, mat, params)
        dt_c = self.cfl * _min(h / (c + _safe_norm(p.velocity[f])))
        b = lay.boundary
        if b.stop > b.start:  # moving walls and bodies: their speed against the fastest sound speed
            c_max = jnp.max(c, initial=0.0)
            dt_c = jnp.minimum(dt_c, self.cfl * _min(p.h[b] / (c_max + _safe_norm(p.velocity[b]))))
        mu = params.viscosity[mat]
        dt_v = self.viscous * _min(jnp.where(mu > 0, h**2 * rho / jnp.where(mu > 0, mu, 1.0), jnp.inf))
        a = _safe_norm(state.acceleration[f])
        dt_f = self.force * _min(jnp.where(a > 0, jnp.sqrt(h / jnp.where(a > 0, a, 1.0)), jnp.inf))
        sigma = params.surface_tension
        st = jnp.sqrt(rho * h**3 / (2 * math.pi * jnp.where(sigma > 0, sigma, 1.0)))
        dt_s = self.surface_tension * _min(jnp.where(sigma > 0, st, jnp.inf))
        return {"acoustic": dt_c, "viscous": dt_v, "force": dt_f, "surface_tension": dt_s}

    def __call__(self, scheme, state, params):
        lim = self.limits(scheme, state, params)
        dt = jnp.minimum(jnp.minimum(lim["acoustic"], lim["viscous"]), jnp.minimum(lim["force"],
                                                                                    lim["surface_tension"]))
        dt = jnp.minimum(dt, jnp.asarray(self.dt_max, dt.dtype)).astype(state.particles.position.dtype)
        return dt if self.differentiable else jax.lax.stop_gradient(dt)
