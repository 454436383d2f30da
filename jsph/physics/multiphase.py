"""Multiphase pair terms: the inter-particle averaged forms of Hu & Adams (2006, JCP 213:844, eqs. 8-10),
with the seed's variable smoothing length (the pair geometry's h_ij, grad_i W_ij, Shi et al. 2017).

Pressure (Hu & Adams 2006, eq. 8 with the density-weighted inter-particle pressure of their eq. 10):
    m_i dv_i/dt = - sum_j (V_i^2 + V_j^2) pbar_ij grad_i W_ij,   V = m / rho,
    pbar_ij = (rho_j p_i + rho_i p_j) / (rho_i + rho_j),
with the pair volume weight V_i^2 + V_j^2 replaced by default by 2 V_i V_j (``volumes="product"``; "squares" is
Hu & Adams's own). The two are the same where neighbours have one volume, as on a uniform model at any
density ratio (V = m / rho ~ dx^d in both phases; they differ by (V_i - V_j)^2, ~1e-4 relative from the
liquid's compression). On a graded model they are not: with the product a uniform pressure p_i leaves the
residual 2 p_i / rho_i sum_j V_j grad_i W_ij (the zeroth-order error of the particle distribution, that of
the seed's single-phase form), with the squares a coarser neighbour weighs V_j^2 / V_i instead of V_j. Hu &
Adams's volumes are 1 / sum_j W_ij (number density), for which the squares are their variational form;
here V = m / rho follows the continuity equation. Measured (issue 10, session 20; the graded bubble boxes
with a single fluid at rest, ratio 3, float64 first right-hand side per 1000 Pa of uniform pressure): 90th
percentile 1.67 -> 0.73 m/s^2 in 3D, 1.33 -> 1.21 in 2D; velocities at t = 0.1 s (float32 runs) 99th
percentile 0.060 -> 0.020 m/s in 3D, 0.019 -> 0.016 in 2D (a uniform box at rest: 0.007 / 0.015).
Across a 1000:1 interface pbar_ij is the light phase's pressure (a continuous interface pressure: the
heavy particle is not pushed by the light particle's small mass times a large 1/rho_i^2 factor as in the
single-phase forms). For one material and uniform volumes it reduces to the seed's form.

Viscosity (Hu & Adams 2006, eq. 9, with the inter-particle harmonic viscosity; the same volume weights):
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


#: pair volume weights: "squares" V_i^2 + V_j^2 (Hu & Adams 2006) | "product" 2 V_i V_j (see the module doc)
VOLUMES = ("squares", "product")


def pair_volumes(vi, vj, volumes: str = "product"):
    """The pair's volume weight: V_i^2 + V_j^2 ("squares", Hu & Adams 2006) or 2 V_i V_j ("product")."""
    check_volumes(volumes)
    return 2.0 * vi * vj if volumes == "product" else vi * vi + vj * vj


def check_mean(mean: str) -> None:
    if mean not in ("harmonic", "arithmetic"):
        raise ValueError(f"mean: must be 'harmonic' or 'arithmetic', got {mean!r}")


def check_volumes(volumes: str) -> None:
    if volumes not in VOLUMES:
        raise ValueError(f"volumes: must be one of {', '.join(VOLUMES)}, got {volumes!r}")


def multiphase_pressure(pi, pj, g, volumes: str = "product"):
    """One pair's Hu & Adams (2006) pressure acceleration on i, shape [d] (free-slip side walls j: the
    uniform-pressure part along their normal only, ``physics.walls.push_axes``; ``volumes``: ``pair_volumes``)."""
    vi, vj = pi.m / pi.rho, pj.m / pj.rho
    f = -pair_volumes(vi, vj, volumes) / pi.m * g.grad_w
    return push_axes(pj, interface_pressure(pi, pj) * f, pi.p * f)


def viscous_pair_factor(pi, pj, g, mean: str = "harmonic", volumes: str = "product"):
    """The scalar of the Hu & Adams (2006) viscous pair, eta_ij w_ij (x_ij . grad_i W_ij) / (m_i (r_ij^2 + 0.01
    h_ij^2)) with the pair volumes w_ij (``pair_volumes``) and the pair viscosity eta_ij (``mean``: harmonic
    2 mu_i mu_j / (mu_i + mu_j) as Hu & Adams, or arithmetic (mu_i + mu_j) / 2); symmetric in i, j but 1 / m_i."""
    vi, vj = pi.m / pi.rho, pj.m / pj.rho
    mu_sum = pi.mu + pj.mu
    if mean == "arithmetic":
        eta = 0.5 * mu_sum
    else:
        eta = jnp.where(mu_sum > 0, 2.0 * pi.mu * pj.mu / jnp.where(mu_sum > 0, mu_sum, 1.0), 0.0)
    return eta * pair_volumes(vi, vj, volumes) * dot(g.dx, g.grad_w) / (pi.m * (g.r**2 + 0.01 * g.h**2))


def multiphase_viscosity(pi, pj, g, mean: str = "harmonic", volumes: str = "product"):
    """One pair's Hu & Adams (2006) viscous acceleration on i, shape [d] (``mean``, ``volumes``:
    ``viscous_pair_factor``)."""
    return viscous_pair_factor(pi, pj, g, mean, volumes) * (pi.v_visc - pj.v_visc)


class MultiphasePressure(AbstractTerm):
    """Hu & Adams (2006) -sum_j 2 V_i V_j pbar_ij grad_i W_ij / m_i; every neighbour (walls: Adami pressure).
    ``volumes``: "product" (2 V_i V_j, default) or "squares" (V_i^2 + V_j^2, Hu & Adams's own; the module doc)."""

    produces: ClassVar[str] = "acceleration"
    neighbours: ClassVar[str] = "all"
    volumes: str = eqx.field(static=True, default="product")

    def __check_init__(self):
        check_volumes(self.volumes)

    def pair(self, pi, pj, g, params):
        return multiphase_pressure(pi, pj, g, self.volumes)


class MultiphaseViscosity(AbstractTerm):
    """Hu & Adams (2006) inter-particle averaged viscosity with ``params.viscosity`` [M]; every neighbour.
    ``mean``: "harmonic" (Hu & Adams) or "arithmetic" pair viscosity; ``volumes`` as ``MultiphasePressure``."""

    produces: ClassVar[str] = "acceleration"
    neighbours: ClassVar[str] = "all"
    mean: str = eqx.field(static=True, default="harmonic")
    volumes: str = eqx.field(static=True, default="product")

    def __check_init__(self):
        check_mean(self.mean)
        check_volumes(self.volumes)

    def pair(self, pi, pj, g, params):
        return multiphase_viscosity(pi, pj, g, self.mean, self.volumes)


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
