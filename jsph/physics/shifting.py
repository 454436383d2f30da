"""Particle shifting (Sun, Colagrossi, Marrone & Zhang 2017, the delta+-SPH shift):

    delta r_i = - C (2 h_i)^2 sum_j [1 + R (W_ij / W(dx_i))^n] grad_i W_ij V_j,
    R = 0.2, n = 4, C = CFL * Ma with CFL = c0 dt / h_i and Ma = ``params.shifting`` (= U_ref / c0),

applied to the fluid after each step. C carries the step dt (the shift is a displacement per step of
a shifting velocity), so the shift per unit time does not change with the adaptive step; dx_i = h_i / (h/dx)_i is the spacing implied by the
particle's own h (= its spacing for FIXED h; finite for CONSTANT/ADAPTIVE h on graded models,
where W(dx_i, h) could otherwise be 0). It keeps the particle distribution regular where
standard SPH degrades (the Taylor-Green vortex started from a lattice loses accuracy after
t ~ 0.1 without it). It needs a full kernel support, so it is for scenes without a free surface.
"""

from __future__ import annotations

from typing import ClassVar

from .term import AbstractTerm


def shifting_sum(pi, pj, g, w_dx):
    """One pair's [d] contribution to sum_j [1 + R (W_ij/W(dx))^n] grad_i W_ij V_j (R = 0.2, n = 4)."""
    return (1.0 + 0.2 * (g.w / w_dx) ** 4) * g.grad_w * pj.m / pj.rho


class ParticleShifting(AbstractTerm):
    """The delta+-SPH shift of Sun et al. (2017), C = Ma c0 dt / h_i with Ma = ``params.shifting``."""

    produces: ClassVar[str] = "shift"
    neighbours: ClassVar[str] = "all"

    def pair(self, pi, pj, g, params):
        return shifting_sum(pi, pj, g, pi.w_dx)

    def row_scale(self, pi, params, dt):
        c0 = params.c0[pi.material]
        return -params.shifting * c0 * dt / pi.h * (2.0 * pi.h) ** 2
