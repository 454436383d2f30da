"""Continuity equation in the seed's form (Shi et al. 2017, variable h):

    d rho_i / dt = sum_j m_j (rho_i / rho_j) v_ij . grad_i W(r_ij, h_ij),   v_ij = v_i - v_j.

Walls enter with their own (prescribed) velocity and extrapolated density.
"""

from __future__ import annotations

from typing import ClassVar

from .term import AbstractTerm, dot


def continuity(pi, pj, g):
    """One pair's contribution to d rho_i/dt (scalar). pi, pj: ParticleView of one particle."""
    return pj.m * pi.rho / pj.rho * dot(pi.v - pj.v, g.grad_w)


class Continuity(AbstractTerm):
    """d rho_i/dt = sum_j m_j (rho_i/rho_j) v_ij . grad_i W_ij (Shi et al. 2017); every neighbour."""

    produces: ClassVar[str] = "density_rate"
    neighbours: ClassVar[str] = "all"

    def pair(self, pi, pj, g, params):
        return continuity(pi, pj, g)
