"""Analytic calibration targets that scenes provide (``Scene.analytic_loss``).

Each is a small equinox Module, jittable and differentiable, called as ``loss(out, p0) -> scalar``
with ``out`` a rollout (``out.info.time``, ``out.info.kinetic_energy`` per step; ``out.final`` the
last frame) and ``p0`` the initial ``Particles``; ``loss.description`` says what it compares and
``loss.save_every(n_steps)`` which frames it needs (None: the final frame and the per-step info).
Fluid rows are the first ``n_fluid`` (the [fluid | walls] order of ``SceneBuilder``).

* :class:`KineticEnergyDecay` (taylor_green): L = mean_n (E_n / (E_0 exp(-16 pi^2 t_n / Re)) - 1)^2,
  E_n the fluid kinetic energy after step n (Taylor & Green 1937).
* :class:`HydrostaticPressure` (hydrostatic): L = mean_interior ((p - rho0 g (H - y)) / (rho0 g H))^2 at
  the final frame, over the fluid particles that start more than 3 dx from the bottom and the surface.
* :class:`PoiseuilleProfile` (poiseuille): L = mean ((u - u_series(y, t)) / u_max)^2 at the final
  frame (start-up series of Morris et al. 1997).
"""

from __future__ import annotations

import math

import equinox as eqx
import jax.numpy as jnp
import numpy as np

from ..state import fluid_kinetic_energy


class AbstractAnalyticLoss(eqx.Module):
    """``loss(out, p0) -> scalar``; ``description`` names the comparison."""

    description: str = eqx.field(static=True)

    def save_every(self, n_steps: int):
        return None

    def __call__(self, out, p0):
        raise NotImplementedError


class KineticEnergyDecay(AbstractAnalyticLoss):
    """Fluid kinetic energy against E_0 exp(-16 pi^2 t / Re) after every step (Taylor-Green vortex)."""

    n_fluid: int = eqx.field(static=True)
    re: float = eqx.field(static=True)

    def __call__(self, out, p0):
        e0 = fluid_kinetic_energy(p0.mass, p0.velocity, self.n_fluid)
        exact = e0 * jnp.exp(-16.0 * math.pi**2 * out.info.time / self.re)
        return jnp.mean((out.info.kinetic_energy / exact - 1.0) ** 2)


class HydrostaticPressure(AbstractAnalyticLoss):
    """Final fluid pressure against rho0 g (H - y), over the ``interior`` rows (a 0/1 weight [n_fluid])."""

    n_fluid: int = eqx.field(static=True)
    depth: float = eqx.field(static=True)
    g: float = eqx.field(static=True)
    rho0: float = eqx.field(static=True)
    interior: jnp.ndarray

    @classmethod
    def create(cls, description: str, p0, n_fluid: int, *, depth: float, g: float, rho0: float, dx: float):
        """Interior = fluid particles starting more than 3 dx from the bottom and from the surface y = H."""
        y0 = np.asarray(p0.position[:n_fluid, -1])
        mask = ((y0 > 3 * dx) & (y0 < depth - 3 * dx)).astype(np.float64)
        return cls(description, n_fluid, float(depth), float(g), float(rho0), jnp.asarray(mask, p0.position.dtype))

    def __call__(self, out, p0):
        nf, fr = self.n_fluid, out.final
        y, p = fr.position[:nf, 1], fr.pressure[:nf]
        err = (p - self.rho0 * self.g * (self.depth - y)) / (self.rho0 * self.g * self.depth)
        return jnp.sum(self.interior * err**2) / jnp.sum(self.interior)


class PoiseuilleProfile(AbstractAnalyticLoss):
    """Final u(y) against the start-up Poiseuille series, normalised by u_max."""

    n_fluid: int = eqx.field(static=True)
    force: float = eqx.field(static=True)
    width: float = eqx.field(static=True)
    nu: float = eqx.field(static=True)
    u_max: float = eqx.field(static=True)

    def __call__(self, out, p0):
        nf, fr = self.n_fluid, out.final
        y, u = fr.position[:nf, 1], fr.velocity[:nf, 0]
        exact = poiseuille_series(y, fr.time, self.force, self.width, self.nu)
        return jnp.mean(((u - exact) / self.u_max) ** 2)


def poiseuille_series(y, t, F, L, nu, n_terms: int = 100):
    """Start-up Poiseuille u(y, t) between plates y = 0, L driven by F (Morris et al. 1997), jnp."""
    k = 2.0 * jnp.arange(n_terms) + 1.0
    terms = (4 * F * L**2 / (nu * math.pi**3 * k**3) * jnp.sin(k * math.pi * y[:, None] / L)
             * jnp.exp(-(k**2) * math.pi**2 * nu * t / L**2))
    return F / (2 * nu) * y * (L - y) - jnp.sum(terms, axis=1)
