"""Pressure part of the momentum equation in the seed's (Shi et al. 2017) symmetric form:

    dv_i/dt = - sum_j m_j (p_i + p_j) / (rho_i rho_j) grad_i W_ij

(the stress sigma = -p I of the seed's momentum equation). The pair value is antisymmetric in
(i, j) up to the mass factor, so sum_i m_i dv_i/dt = 0: linear momentum is conserved.
"""

from __future__ import annotations

from typing import ClassVar

from .term import AbstractTerm


def pressure_acceleration(pi, pj, g):
    """One pair's pressure acceleration on i, shape [d]."""
    return -pj.m * (pi.p + pj.p) / (pi.rho * pj.rho) * g.grad_w


class PressureGradient(AbstractTerm):
    """-sum_j m_j (p_i + p_j)/(rho_i rho_j) grad_i W_ij (Shi et al. 2017); every neighbour."""

    produces: ClassVar[str] = "acceleration"
    neighbours: ClassVar[str] = "all"

    def pair(self, pi, pj, g, params):
        return pressure_acceleration(pi, pj, g)
