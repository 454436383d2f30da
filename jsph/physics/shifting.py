"""Particle shifting (Sun, Colagrossi, Marrone & Zhang 2017, the delta+-SPH shift):

    delta r_i = - C (2 h_i)^2 sum_j [1 + R (W_ij / W(dx_i))^n] grad_i W_ij V_j,
    R = 0.2, n = 4, C = CFL * Ma with CFL = c0 dt / h_i and Ma = ``params.shifting`` (= U_ref / c0),

applied to the fluid after each step. C carries the step dt (the shift is a displacement per step of
a shifting velocity), so the shift per unit time does not change with the adaptive step; dx_i = h_i / (h/dx)_i is the spacing implied by the
particle's own h (= its spacing for FIXED h; finite for CONSTANT/ADAPTIVE h on graded models,
where W(dx_i, h) could otherwise be 0). It keeps the particle distribution regular where
standard SPH degrades (the Taylor-Green vortex started from a lattice loses accuracy after
t ~ 0.1 without it). It needs a full kernel support, so it is for scenes without a free surface.

C (2 h)^2 = Ma c0 dt (2 h)^2 / h = U_ref dt 4 h: the sound speed cancels, the shift's scale is the flow's
velocity U_ref = Ma c0. With several materials c0 is the first material's (``reference_sound_speed``: the
liquid, on which a scene's Ma is defined), not each particle's own: a light phase given the liquid's Tait
stiffness has c_light = c0 sqrt(rho_l gamma_light / (rho_light gamma_l)) (14 c0 at 1000:1), and its own c0
would shift it 14x more per unit time than the liquid around it (measured on Hysing test case 2 at
r0/dx = 10: the bubble's particles spread apart from t ~ 2 and the run blows up at t = 2.6;
docs/multiphase.md).
"""

from __future__ import annotations

from typing import ClassVar

from .term import AbstractTerm


def reference_sound_speed(params):
    """c0 of material 0 (the liquid: a scene's shifting Ma is U_ref / c0 of it); the same for every particle."""
    return params.c0[0]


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
        return -params.shifting * reference_sound_speed(params) * dt / pi.h * (2.0 * pi.h) ** 2
