"""Viscous terms.

Artificial viscosity (Monaghan 1992), added to the momentum equation as
    dv_i/dt -= sum_j m_j Pi_ij grad_i W_ij,
    Pi_ij = (-alpha cbar_ij mu_ij + beta mu_ij^2) / rhobar_ij   if v_ij . x_ij < 0, else 0,
    mu_ij = h_ij v_ij . x_ij / (r_ij^2 + 0.01 h_ij^2).

Laminar viscosity (Morris, Fox & Zhu 1997, eq. 8):
    dv_i/dt += sum_j m_j (mu_i + mu_j) x_ij . grad_i W_ij / (rho_i rho_j (r_ij^2 + 0.01 h_ij^2)) v_ij.
Walls enter with the ghost velocity v_visc (no-slip, Adami et al. 2012).
"""

from __future__ import annotations

from typing import ClassVar

import jax.numpy as jnp

from .term import AbstractTerm, dot


def artificial_pi(pi, pj, g, alpha, beta):
    """Monaghan's Pi_ij (scalar), zero for receding pairs."""
    vij = pi.v_visc - pj.v_visc
    vr = dot(vij, g.dx)
    mu = g.h * vr / (g.r**2 + 0.01 * g.h**2)
    cbar = 0.5 * (pi.c + pj.c)
    rhobar = 0.5 * (pi.rho + pj.rho)
    return jnp.where(vr < 0, (-alpha * cbar * mu + beta * mu**2) / rhobar, 0.0)


def artificial_viscosity(pi, pj, g, alpha, beta):
    """One pair's artificial-viscosity acceleration on i, shape [d]."""
    return -pj.m * artificial_pi(pi, pj, g, alpha, beta) * g.grad_w


def laminar_viscosity(pi, pj, g):
    """One pair's Morris et al. (1997) viscous acceleration on i, shape [d]."""
    vij = pi.v_visc - pj.v_visc
    factor = pj.m * (pi.mu + pj.mu) * dot(g.dx, g.grad_w) / (pi.rho * pj.rho * (g.r**2 + 0.01 * g.h**2))
    return factor * vij


class ArtificialViscosity(AbstractTerm):
    """Monaghan (1992) Pi_ij with ``params.alpha``, ``params.beta``; every neighbour (walls: ghost velocity)."""

    produces: ClassVar[str] = "acceleration"
    neighbours: ClassVar[str] = "all"

    def pair(self, pi, pj, g, params):
        return artificial_viscosity(pi, pj, g, params.alpha, params.beta)


class LaminarViscosity(AbstractTerm):
    """Morris, Fox & Zhu (1997) laminar viscosity with ``params.viscosity`` [M]; every neighbour."""

    produces: ClassVar[str] = "acceleration"
    neighbours: ClassVar[str] = "all"

    def pair(self, pi, pj, g, params):
        return laminar_viscosity(pi, pj, g)
