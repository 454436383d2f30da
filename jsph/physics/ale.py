"""Consistent particle shifting: the shift as a transport velocity with its ALE corrections
(Sun, Colagrossi, Marrone, Antuono & Zhang 2019, "A consistent approach to particle shifting in the
delta-plus-SPH model", CMAME 348; the quasi-Lagrangian form of Oger et al. 2016).

A particle moves with u_i + du_i, du_i the delta+-SPH shifting velocity (Sun et al. 2017):

    du_i = - Ma c0 (2 h_i)^2 / h_i  sum_j [1 + R (W_ij / W(dx_i))^n] grad_i W_ij V_j,   R = 0.2, n = 4,

the displacement per step of ``physics/shifting.py`` divided by dt. Its ALE corrections follow from
d/dt|_{u + du} = D/Dt + du . grad (no term is dropped):

    d rho_i/dt  += du_i . grad rho_i = sum_j (rho_j - rho_i) (du_i . grad_i W_ij) V_j
    d u_i/dt    += (grad u)_i du_i  = sum_j (u_j - u_i)     (du_i . grad_i W_ij) V_j

(first-order-consistent difference gradients, V_j = m_j / rho_j). Without them a shifted particle
carries its velocity and density to a place where the flow has other values: an error of order
du . grad u per unit time (on the Taylor-Green vortex it is small next to the error of a background
pressure: docs/validation.md compares both). Masses stay constant (as Sun et al. 2019), so total momentum is conserved to the order of
the correction only; positions take x += dt du after the step (``ShiftDisplacement``).
"""

from __future__ import annotations

from typing import ClassVar

from .shifting import reference_sound_speed, shifting_sum
from .term import AbstractTerm, dot

#: the auxiliary field [N, d] holding du_i (zero on wall and body rows)
SHIFT_VELOCITY = "shift_velocity"


class ShiftingVelocity(AbstractTerm):
    """du_i = -Ma c0 (2 h_i)^2 / h_i sum_j [1 + R (W_ij/W(dx_i))^n] grad_i W_ij V_j (Sun et al. 2017),
    Ma = ``params.shifting``, c0 the first material's (``shifting.reference_sound_speed``); an auxiliary field
    read by the ALE corrections and the position update."""

    produces: ClassVar[str] = SHIFT_VELOCITY
    neighbours: ClassVar[str] = "all"

    def pair(self, pi, pj, g, params):
        return shifting_sum(pi, pj, g, pi.w_dx)

    def row_scale(self, pi, params, dt):
        return -params.shifting * reference_sound_speed(params) * (2.0 * pi.h) ** 2 / pi.h


class ALEDensity(AbstractTerm):
    """d rho_i/dt += sum_j (rho_j - rho_i) (du_i . grad_i W_ij) m_j/rho_j (Sun et al. 2019): du . grad rho."""

    produces: ClassVar[str] = "density_rate"
    neighbours: ClassVar[str] = "all"

    def pair(self, pi, pj, g, params):
        return (pj.rho - pi.rho) * dot(pi.aux[SHIFT_VELOCITY], g.grad_w) * pj.m / pj.rho


class ALEVelocity(AbstractTerm):
    """d u_i/dt += sum_j (u_j - u_i) (du_i . grad_i W_ij) m_j/rho_j (Sun et al. 2019): (grad u) du."""

    produces: ClassVar[str] = "acceleration"
    neighbours: ClassVar[str] = "all"
    is_force: ClassVar[bool] = False  # not a force between particles: left out of BodyLoads

    def pair(self, pi, pj, g, params):
        return (pj.v - pi.v) * (dot(pi.aux[SHIFT_VELOCITY], g.grad_w) * pj.m / pj.rho)


def ale_shifting_terms(free_surface: bool = False) -> tuple:
    """The three terms of consistent shifting (the transport velocity and both corrections); ``free_surface``:
    with the two sums of the delta+-SPH free-surface rule (``physics/free_surface.py``: du tangential in the
    surface layers, zero on splashes), for scenes with a free surface."""
    from .free_surface import free_surface_terms

    return (ShiftingVelocity(), *(free_surface_terms() if free_surface else ()), ALEDensity(), ALEVelocity())
