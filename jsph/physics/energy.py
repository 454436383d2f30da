"""Energy equation in the seed's form (Shi et al. 2017), sigma = -p I, no heat flux (H_i = 0):

    de_i/dt = 1/2 sum_j m_j [(p_i + p_j)/(rho_i rho_j) + Pi_ij] v_ij . grad_i W_ij.
"""

from __future__ import annotations

from typing import ClassVar

from .term import AbstractTerm, dot
from .viscosity import artificial_pi


def energy_rate(pi, pj, g, alpha, beta):
    """One pair's contribution to de_i/dt (scalar)."""
    coeff = (pi.p + pj.p) / (pi.rho * pj.rho) + artificial_pi(pi, pj, g, alpha, beta)
    return 0.5 * pj.m * coeff * dot(pi.v - pj.v, g.grad_w)


class EnergyEquation(AbstractTerm):
    """de_i/dt of the seed (Shi et al. 2017) with Monaghan's Pi_ij; every neighbour."""

    produces: ClassVar[str] = "energy_rate"
    neighbours: ClassVar[str] = "all"

    def pair(self, pi, pj, g, params):
        return energy_rate(pi, pj, g, params.alpha, params.beta)
