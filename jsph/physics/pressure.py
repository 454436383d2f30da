"""Pressure part of the momentum equation in the seed's (Shi et al. 2017) symmetric form:

    dv_i/dt = - sum_j m_j (p_i + p_j) / (rho_i rho_j) grad_i W_ij

(the stress sigma = -p I of the seed's momentum equation). The pair value is antisymmetric in
(i, j) up to the mass factor, so sum_i m_i dv_i/dt = 0: linear momentum is conserved.
"""

from __future__ import annotations

from typing import ClassVar

from .free_surface import GRADIENT_CORRECTION
from .term import AbstractTerm, dot
from .walls import push_axes


def pressure_acceleration(pi, pj, g):
    """One pair's pressure acceleration on i, shape [d] (free-slip side walls j: their normal part only,
    ``physics.walls.push_axes``)."""
    return push_axes(pj, -pj.m * (pi.p + pj.p) / (pi.rho * pj.rho) * g.grad_w)


class PressureGradient(AbstractTerm):
    """-sum_j m_j (p_i + p_j)/(rho_i rho_j) grad_i W_ij (Shi et al. 2017); every neighbour."""

    produces: ClassVar[str] = "acceleration"
    neighbours: ClassVar[str] = "all"

    def pair(self, pi, pj, g, params):
        return pressure_acceleration(pi, pj, g)


class CorrectedPressureGradient(AbstractTerm):
    """-sum_j m_j (p_i + p_j)/(rho_i rho_j) (L_i + L_j)/2 grad_i W_ij: the seed's pressure term with the
    kernel-gradient correction L (``physics.free_surface.gradient_correction``, Bonet & Lok 1999) averaged over
    the pair, so the pair value stays antisymmetric and linear momentum is conserved (the symmetric-L form of
    e.g. Zhang, Rezavand & Hu 2021's SPHinXsys corrections). It removes the lattice-moment error of the
    uncorrected gradient (0.32 % at h = 1.23 dx: the hydrostatic slope, docs/validation.md); L = I at a free
    surface and on rows without a moment."""

    produces: ClassVar[str] = "acceleration"
    neighbours: ClassVar[str] = "all"
    reads: ClassVar[tuple[str, ...]] = (GRADIENT_CORRECTION,)

    def pair(self, pi, pj, g, params):
        lg = dot(0.5 * (pi.aux[GRADIENT_CORRECTION] + pj.aux[GRADIENT_CORRECTION]), g.grad_w)  # L @ grad W
        return push_axes(pj, -pj.m * (pi.p + pj.p) / (pi.rho * pj.rho) * lg)
