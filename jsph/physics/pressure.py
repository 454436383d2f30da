"""Pressure part of the momentum equation in the seed's (Shi et al. 2017) symmetric form:

    dv_i/dt = - sum_j m_j (p_i + p_j) / (rho_i rho_j) grad_i W_ij

(the stress sigma = -p I of the seed's momentum equation). The pair value is antisymmetric in
(i, j) up to the mass factor, so sum_i m_i dv_i/dt = 0: linear momentum is conserved.

The price of that symmetry: a uniform pressure p0 gives dv_i/dt = -(2 p0 / rho_i) sum_j V_j grad_i W_ij
(V_j = m_j / rho_j), zero only where the neighbours sit symmetrically (a lattice). On disordered particles it
is a zero-order error force proportional to the pressure level, which keeps turning flow energy into particle
noise (the Taylor-Green vortex's decay error grew with c0 and with resolution, docs/validation.md). The
difference form (``DifferencePressureGradient``) is exact for a uniform pressure and does not conserve
momentum exactly.
"""

from __future__ import annotations

from typing import ClassVar

from .free_surface import GRADIENT_CORRECTION
from .term import AbstractTerm, dot
from .walls import push_axes


def pressure_acceleration(pi, pj, g):
    """One pair's pressure acceleration on i, shape [d] (free-slip side walls j: the uniform-pressure part,
    p_j = p_i, along their normal only, ``physics.walls.push_axes``)."""
    return push_axes(pj, -pj.m * (pi.p + pj.p) / (pi.rho * pj.rho) * g.grad_w,
                     -pj.m * (2.0 * pi.p) / (pi.rho * pj.rho) * g.grad_w)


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
        return push_axes(pj, -pj.m * (pi.p + pj.p) / (pi.rho * pj.rho) * lg,
                         -pj.m * (2.0 * pi.p) / (pi.rho * pj.rho) * lg)


def difference_pressure_acceleration(pi, pj, g):
    """One pair's -(1/rho_i) V_j (p_j - p_i) grad_i W_ij, shape [d] (no uniform-pressure part: free-slip side
    walls push along every axis, ``physics.walls.push_axes``)."""
    return -pj.m * (pj.p - pi.p) / (pi.rho * pj.rho) * g.grad_w


class DifferencePressureGradient(AbstractTerm):
    """-(1/rho_i) sum_j V_j (p_j - p_i) grad_i W_ij, V_j = m_j / rho_j: the pressure gradient in the difference
    form of the SPH gradient (Monaghan 1992, Annu. Rev. Astron. Astrophys. 30:543; Price 2012, J. Comput. Phys.
    231:759), with the pair kernel at h_ij as in the seed. It is exact for a uniform pressure on any
    particle arrangement (the zero-order error of the symmetric form is gone) but the pair value is not
    antisymmetric, so linear momentum is conserved only to the discretisation error (as with the consistent
    shift's ALE terms). Without a uniform-pressure repulsion it does not keep particles apart by itself: use
    it with particle shifting (the Taylor-Green scene's default). Every neighbour."""

    produces: ClassVar[str] = "acceleration"
    neighbours: ClassVar[str] = "all"

    def pair(self, pi, pj, g, params):
        return difference_pressure_acceleration(pi, pj, g)


#: the pressure-gradient forms by the name scenes use for them (the ``pressure`` scene option)
PRESSURE_FORMS = {"symmetric": PressureGradient, "difference": DifferencePressureGradient}
