"""The Laplacian-corrected laminar viscosity: the Morris operator renormalised by its own second moment.

Morris, Fox & Zhu (1997, eq. 8; ``physics/viscosity.py``) approximate nu lap(v) by

    <lap v>_i = 2 sum_j V_j F_ij (v_j - v_i),        F_ij = - x_ij . grad_i W_ij / (r_ij^2 + 0.01 h_ij^2) >= 0.

A Taylor expansion of v_j about x_i (the first-order terms cancel on a full, symmetric support) gives

    <lap v>_i = B_i : H_i + ...,        B_i = sum_j V_j F_ij x_ij (x) x_ij,

so the operator is the Laplacian only where B_i = I. For a radial kernel and r >> 0.1 h, B_i equals the
moment M_i of the kernel-gradient correction (``physics/free_surface.py``): I in the continuum, but 0.9968 I
on a lattice at h = 1.23 dx, and the regularisation 0.01 h^2 lowers it further, to tr B_i / d = 0.9865
(with the plain operator the start-up Couette flow fits nu_eff = 0.976-0.986 nu, approaching 0.9865 as dx
and t grow, and the steady Poiseuille profile was 1.5-1.8 % too fast: docs/validation.md). The corrected
operator divides by the isotropic part of B_i,

    s_i = d / tr B_i   where lambda_i > 0.75 (inside the fluid),   s_i = 1 elsewhere,
    dv_i/dt += sum_j s_ij * (Morris pair term),   s_ij = (s_i + s_j) / 2 for fluid i and j, else the fluid
                                                  particle's s (s_i for a wall/body j; s_j for a body row i),

the scalar (trace) form of the second-derivative renormalisation of Schwaiger (2008, IJNME 75, "An implicit
corrected SPH formulation for thermal diffusion with linear free surface boundary conditions") and Fatehi &
Manzari (2011, Comput. Math. Appl. 61, sec. 3). The scalar form keeps the pair value a multiple of v_ij, so
the force between two fluid particles stays antisymmetric (linear momentum is conserved) and no second
neighbour pass for the velocity gradient is needed; it is exact for the isotropic B of a full support (the
interior, and fluid next to Adami dummy walls, whose particles fill the support). Wall and body rows have an
incomplete support of their own beyond the dummy layers, so a fluid-wall or fluid-body pair uses the fluid
particle's s on both sides (the load on a rigid body, ``BodyLoads``, is then the exact reaction).
At a free surface (lambda <= 0.75, the indicator of Marrone et al. 2010) the support is cut and the trace
would overstate the correction; the plain operator is kept there. s jumps there from 1 to d / tr B (up to
~1.14 in 2D just inside the threshold): no default free-surface scene uses this term.
"""

from __future__ import annotations

from typing import ClassVar

import jax.numpy as jnp

from .free_surface import SURFACE, surface_lambda
from .term import AbstractTerm, dot
from .viscosity import laminar_viscosity

#: aux of the moment stage: tr B_i [N]; and the stage's per-particle factor s_i [N]
LAPLACIAN_MOMENT = "laplacian_moment"
VISCOUS_CORRECTION = "viscous_correction"


def morris_weight(g):
    """F_ij = - x_ij . grad_i W_ij / (r_ij^2 + 0.01 h_ij^2), the Morris operator's pair weight (>= 0)."""
    return -dot(g.dx, g.grad_w) / (g.r**2 + 0.01 * g.h**2)


class LaplacianMoment(AbstractTerm):
    """tr B_i = sum_j V_j F_ij r_ij^2: the trace of the Morris operator's second moment (module docstring)."""

    produces: ClassVar[str] = LAPLACIAN_MOMENT
    neighbours: ClassVar[str] = "all"

    def pair(self, pi, pj, g, params):
        return (pj.m / pj.rho) * morris_weight(g) * g.r**2


def viscous_correction(trace, moment):
    """s_i [n] = d / tr B_i where lambda_i(M_i) > 0.75, else 1 (``trace`` [n], ``moment`` [n, d, d])."""
    d = moment.shape[-1]
    inside = (surface_lambda(moment) > SURFACE) & (trace > 0)
    return jnp.where(inside, d / jnp.where(inside, trace, 1.0), 1.0)


class CorrectedLaminarViscosity(AbstractTerm):
    """Morris et al. (1997) laminar viscosity times s_ij (module docstring): the Laplacian-corrected operator;
    every neighbour, walls with the ghost velocity (Adami et al. 2012)."""

    produces: ClassVar[str] = "acceleration"
    neighbours: ClassVar[str] = "all"
    reads: ClassVar[tuple[str, ...]] = (VISCOUS_CORRECTION,)

    def pair(self, pi, pj, g, params):
        si, sj = pi.aux[VISCOUS_CORRECTION], pj.aux[VISCOUS_CORRECTION]
        s = jnp.where(pi.fluid * pj.fluid > 0, 0.5 * (si + sj), jnp.where(pi.fluid > 0, si, sj))
        return s * laminar_viscosity(pi, pj, g)
