"""Multiphase pair terms: the inter-particle averaged forms of Hu & Adams (2006, JCP 213:844, eqs. 8-10),
with the seed's variable smoothing length (the pair geometry's h_ij, grad_i W_ij, Shi et al. 2017).

Pressure (Hu & Adams 2006, eq. 8 with the density-weighted inter-particle pressure of their eq. 10):
    m_i dv_i/dt = - sum_j (V_i^2 + V_j^2) pbar_ij grad_i W_ij,   V = m / rho,
    pbar_ij = (rho_j p_i + rho_i p_j) / (rho_i + rho_j).
Across a 1000:1 interface pbar_ij is the light phase's pressure (a continuous interface pressure: the
heavy particle is not pushed by the light particle's small mass times a large 1/rho_i^2 factor as in the
single-phase forms). For one material and uniform volumes it reduces to the seed's form.

Viscosity (Hu & Adams 2006, eq. 9, with the inter-particle harmonic viscosity):
    m_i dv_i/dt = sum_j 2 mu_i mu_j / (mu_i + mu_j) (V_i^2 + V_j^2) v_ij (x_ij . grad_i W_ij) / (r_ij^2 + 0.01 h_ij^2).
Walls enter with the ghost velocity (no-slip or free-slip, Adami et al. 2012) and the wall's own mu.

Both pair values are antisymmetric in i and j apart from 1/m_i, so sum_i m_i dv_i/dt = 0 (linear
momentum conserved exactly, whatever the density ratio). Density diffusion and artificial viscosity are
kept within one phase (``neighbours = "same_material"``: they would diffuse density or momentum across
the interface as if it were one fluid).
"""

from __future__ import annotations

from typing import ClassVar

import equinox as eqx
import jax.numpy as jnp

from .density_diffusion import density_diffusion
from .term import AbstractTerm, dot
from .viscosity import artificial_viscosity
from .walls import push_axes


def interface_pressure(pi, pj):
    """Hu & Adams (2006) density-weighted pair pressure (rho_j p_i + rho_i p_j) / (rho_i + rho_j)."""
    return (pj.rho * pi.p + pi.rho * pj.p) / (pi.rho + pj.rho)


def multiphase_pressure(pi, pj, g):
    """One pair's Hu & Adams (2006) pressure acceleration on i, shape [d] (free-slip side walls j: their normal
    part only, ``physics.walls.push_axes``)."""
    vi, vj = pi.m / pi.rho, pj.m / pj.rho
    return push_axes(pj, -(vi * vi + vj * vj) * interface_pressure(pi, pj) / pi.m * g.grad_w)


def multiphase_viscosity(pi, pj, g, mean: str = "harmonic"):
    """One pair's Hu & Adams (2006) viscous acceleration on i, shape [d] (``mean``: the pair viscosity,
    harmonic 2 mu_i mu_j / (mu_i + mu_j) as Hu & Adams, or arithmetic (mu_i + mu_j) / 2)."""
    vi, vj = pi.m / pi.rho, pj.m / pj.rho
    mu_sum = pi.mu + pj.mu
    if mean == "arithmetic":
        eta = 0.5 * mu_sum
    else:
        eta = jnp.where(mu_sum > 0, 2.0 * pi.mu * pj.mu / jnp.where(mu_sum > 0, mu_sum, 1.0), 0.0)
    factor = eta * (vi * vi + vj * vj) * dot(g.dx, g.grad_w) / (pi.m * (g.r**2 + 0.01 * g.h**2))
    return factor * (pi.v_visc - pj.v_visc)


class MultiphasePressure(AbstractTerm):
    """Hu & Adams (2006) -sum_j (V_i^2 + V_j^2) pbar_ij grad_i W_ij / m_i; every neighbour (walls: Adami pressure)."""

    produces: ClassVar[str] = "acceleration"
    neighbours: ClassVar[str] = "all"

    def pair(self, pi, pj, g, params):
        return multiphase_pressure(pi, pj, g)


class MultiphaseViscosity(AbstractTerm):
    """Hu & Adams (2006) inter-particle averaged viscosity with ``params.viscosity`` [M]; every neighbour.
    ``mean``: "harmonic" (Hu & Adams) or "arithmetic" pair viscosity."""

    produces: ClassVar[str] = "acceleration"
    neighbours: ClassVar[str] = "all"
    mean: str = eqx.field(static=True, default="harmonic")

    def __check_init__(self):
        if self.mean not in ("harmonic", "arithmetic"):
            raise ValueError(f"mean: must be 'harmonic' or 'arithmetic', got {self.mean!r}")

    def pair(self, pi, pj, g, params):
        return multiphase_viscosity(pi, pj, g, self.mean)


class PhaseDensityDiffusion(AbstractTerm):
    """delta-SPH density diffusion (Molteni & Colagrossi 2009; Fourtakas et al. 2019 hydrostatic correction)
    between particles of the same material only, with the material's own gamma (``params.delta``)."""

    produces: ClassVar[str] = "density_rate"
    neighbours: ClassVar[str] = "same_material"

    def pair(self, pi, pj, g, params):
        return density_diffusion(pi, pj, g, params.delta, params.gravity, params.gamma[pi.material])


class PhaseArtificialViscosity(AbstractTerm):
    """Monaghan (1992) artificial viscosity (``params.alpha``, ``params.beta``) between particles of the same
    material only (fluid-wall pairs excluded too; the physical viscosity acts at walls)."""

    produces: ClassVar[str] = "acceleration"
    neighbours: ClassVar[str] = "same_material"

    def pair(self, pi, pj, g, params):
        return artificial_viscosity(pi, pj, g, params.alpha, params.beta)
