"""Riemann-based WCSPH (Zhang, Hu & Adams 2017, J. Comput. Phys. 335:605, "A weakly compressible SPH method
based on a low-dissipation Riemann solver"), in the seed's variable-h pair form (kernel at h_ij).

Each pair (i, j) is a one-dimensional Riemann problem along e_ij = (x_j - x_i) / r_ij with the left state
(rho_i, U_L = v_i . e_ij, p_i) and the right state (rho_j, U_R = v_j . e_ij, p_j). The linearised (acoustic)
solution with the averages rho_bar = (rho_i + rho_j)/2, c_bar = (c_i + c_j)/2 gives the interface values

    U* = (U_L + U_R)/2 + (p_L - p_R) / (2 rho_bar c_bar)
    P* = (p_L + p_R)/2 + rho_bar beta (U_L - U_R) / 2,   beta = min(eta max(U_L - U_R, 0), c_bar)

(the low-dissipation limiter of the paper, eta = 3: no dissipation in expansion, the full acoustic
dissipation rho c (U_L - U_R) / 2 only from a closing speed of c / eta on). The equations are

    d rho_i / dt = 2 rho_i sum_j V_j (v_i - v*) . grad_i W_ij,   v* = U* e_ij + (vbar - Ubar e_ij)
    d v_i / dt   = -2 sum_j m_j P* / (rho_i rho_j) grad_i W_ij

With grad_i W_ij = |grad W| e_ij this is

    d rho_i / dt = rho_i sum_j V_j [ v_ij . grad_i W_ij - (p_i - p_j) |grad_i W_ij| / (rho_bar c_bar) ]
    d v_i / dt   = -sum_j m_j [ p_i + p_j + rho_bar beta (U_L - U_R) ] / (rho_i rho_j) grad_i W_ij

i.e. the seed's continuity and symmetric pressure terms plus a pressure-jump diffusion of the density (the
Riemann solver's own delta-SPH) and a limited acoustic dissipation in the momentum equation (its own
artificial viscosity, acting only on approaching pairs). Both pair values keep the symmetry of the seed's
form, so mass and linear momentum are conserved as there.

Two choices of this implementation (stated, not the paper's):
* the pressure jump of the density diffusion is taken relative to hydrostatics, (p_i - p_j) -
  rho_bar g . (x_i - x_j), as the hydrostatic correction of delta-SPH (Fourtakas et al. 2019): without it a
  tank at rest diffuses its own hydrostatic gradient; it is applied to fluid-fluid pairs only (wall
  particles carry the Adami et al. 2012 extrapolated pressure, already a hydrostatic balance);
* a wall or body neighbour enters with its own velocity (continuity and the dissipation's U_R) and its
  extrapolated pressure and density, as in the seed's terms (Zhang et al. mirror the fluid state instead).

The density term reads the state's pressures: in a run they are the equation of state of the current densities
(the previous evaluation's ``EquationOfState`` stage, or the initialisation), so the stage order of
``wcsph_stages`` (density before the EOS) needs no extra pass.
"""

from __future__ import annotations

from typing import ClassVar

import equinox as eqx
import jax.numpy as jnp

from .term import AbstractTerm, dot
from .walls import push_axes

#: eta of the low-dissipation limiter (Zhang, Hu & Adams 2017, sec. 3.2)
LIMITER_ETA = 3.0


def _along(g, vector):
    """-x_ij . vector / r_ij: the component along e_ij = (x_j - x_i) / r_ij (0 at r = 0 for a vector that is)."""
    return -dot(g.dx, vector) / jnp.where(g.r > 0, g.r, 1.0)


def riemann_density_rate(pi, pj, g, gravity):
    """One pair's d rho_i/dt (scalar): the continuity term plus the Riemann pressure-jump diffusion."""
    rho_bar = 0.5 * (pi.rho + pj.rho)
    c_bar = 0.5 * (pi.c + pj.c)
    jump = (pi.p - pj.p) - rho_bar * dot(gravity, g.dx)  # relative to hydrostatics
    diffusion = pi.fluid * pj.fluid * jump * _along(g, g.grad_w) / (rho_bar * c_bar)  # |grad W| = e . grad W
    return pj.m * pi.rho / pj.rho * (dot(pi.v - pj.v, g.grad_w) - diffusion)


def riemann_pressure_acceleration(pi, pj, g, eta=LIMITER_ETA):
    """One pair's -m_j 2 P* / (rho_i rho_j) grad_i W_ij, shape [d] (free-slip side walls j: the part with
    p_j = p_i, the dissipation included, along their normal only: no friction; ``physics.walls.push_axes``)."""
    rho_bar = 0.5 * (pi.rho + pj.rho)
    c_bar = 0.5 * (pi.c + pj.c)
    closing = _along(g, pi.v - pj.v)  # U_L - U_R: > 0 approaching
    beta = jnp.minimum(eta * jnp.maximum(closing, 0.0), c_bar)
    dissipation = rho_bar * beta * closing
    p_star2 = pi.p + pj.p + dissipation
    return push_axes(pj, -pj.m * p_star2 / (pi.rho * pj.rho) * g.grad_w,  # uniform: the same with p_j = p_i
                     -pj.m * (2.0 * pi.p + dissipation) / (pi.rho * pj.rho) * g.grad_w)


class RiemannContinuity(AbstractTerm):
    """d rho_i/dt = rho_i sum_j V_j [v_ij . grad W - (p_i - p_j - rho_bar g . x_ij) |grad W| / (rho_bar c_bar)]
    (Zhang, Hu & Adams 2017 with a hydrostatic reference; the diffusion on fluid-fluid pairs); every
    neighbour. Replaces ``Continuity`` + ``DensityDiffusion``."""

    produces: ClassVar[str] = "density_rate"
    neighbours: ClassVar[str] = "all"

    def pair(self, pi, pj, g, params):
        return riemann_density_rate(pi, pj, g, params.gravity)


class RiemannPressureGradient(AbstractTerm):
    """dv_i/dt = -sum_j m_j [p_i + p_j + rho_bar beta (U_L - U_R)] / (rho_i rho_j) grad_i W_ij with the
    low-dissipation limiter beta = min(eta max(U_L - U_R, 0), c_bar) (Zhang, Hu & Adams 2017); every
    neighbour. Replaces ``PressureGradient`` + ``ArtificialViscosity``."""

    produces: ClassVar[str] = "acceleration"
    neighbours: ClassVar[str] = "all"
    eta: float = eqx.field(static=True, default=LIMITER_ETA)

    def pair(self, pi, pj, g, params):
        return riemann_pressure_acceleration(pi, pj, g, self.eta)
