"""Free-surface detection and the free-surface rule of the delta+-SPH shift.

A shift along the concentration gradient (``physics/shifting.py``, ``physics/ale.py``) needs a full kernel
support: at a free surface the missing neighbours make sum_j grad_i W_ij V_j point into the fluid, so the
shift would push surface particles outwards and the surface would swell. Sun, Colagrossi, Marrone & Zhang
(2017, CMAME 315, "The delta-plus-SPH model", sec. 2.3) keep only the tangential part near the surface and
none on splashes, with the free-surface indicator of Marrone et al. (2010, JCP 229):

    M_i = - sum_j V_j x_ij (x) grad_i W_ij              (x_ij = x_i - x_j; the inverse renormalisation matrix)
    lambda_i = smallest eigenvalue of (M_i + M_i^T) / 2     ~1 inside (0.9968 on a lattice at h = 1.23 dx),
                                                         ~0.5 on a flat surface, 0 for an isolated particle
    du_i -> 0                         lambda_i <  0.4   (splash / isolated particles)
    du_i -> (I - n_i n_i^T) du_i      0.4 <= lambda_i <= 0.75   (the surface layers)
    du_i unchanged                    lambda_i >  0.75

Walls and bodies are neighbours like fluid (their dummy particles fill the support, so a particle by a
wall is not "surface"). The normal is the direction of the kernel-sum (concentration) gradient,
n_i = - g_i / |g_i| with g_i = sum_j V_j grad_i W_ij, as in Lind, Xu, Stansby & Rogers (2012, JCP 231);
Sun et al. use the renormalised gradient of lambda, which needs a second neighbour pass; both point along
the outward normal of a surface. lambda enters only through comparisons (no gradient flows through it).
Simplification: the rule acts on lambda alone; Sun et al. also project particles within a support of a surface
particle whose own lambda exceeds 0.75 (a second neighbour pass). Measured on the dam break, lambda alone keeps
the fluid packed (mean nearest-neighbour distance 0.97 dx, no swelling: docs/validation.md, "Stability over
schemes").
"""

from __future__ import annotations

from typing import ClassVar

import jax.numpy as jnp

from .small_matrix import inverse, smallest_eigenvalue
from .term import AbstractTerm

#: auxiliary fields of the transport stage: M_i [N, d, d] and g_i [N, d]
SURFACE_MOMENT = "surface_moment"
KERNEL_GRADIENT = "kernel_gradient"
#: the kernel-gradient correction L_i [N, d, d] (``gradient_correction``; ``pressure.CorrectedPressureGradient``)
GRADIENT_CORRECTION = "gradient_correction"
#: the thresholds of Sun et al. (2017) on lambda
SPLASH, SURFACE = 0.4, 0.75


class PositionMoment(AbstractTerm):
    """M_i = - sum_j V_j x_ij (x) grad_i W_ij (Marrone et al. 2010): the free-surface indicator's matrix."""

    produces: ClassVar[str] = SURFACE_MOMENT
    neighbours: ClassVar[str] = "all"

    def pair(self, pi, pj, g, params):
        return -jnp.outer(g.dx, g.grad_w) * (pj.m / pj.rho)


class KernelGradient(AbstractTerm):
    """g_i = sum_j V_j grad_i W_ij: the kernel-sum gradient whose direction is the inward surface normal."""

    produces: ClassVar[str] = KERNEL_GRADIENT
    neighbours: ClassVar[str] = "all"

    def pair(self, pi, pj, g, params):
        return g.grad_w * (pj.m / pj.rho)


def surface_lambda(moment):
    """lambda_i [n]: the free-surface indicator, the smallest eigenvalue of the symmetric part of M_i [n, d, d]
    (no gradient flows through it)."""
    return smallest_eigenvalue(moment)


def free_surface_shift(du, moment, grad_sum):
    """du [n, d] after the free-surface rule of Sun et al. (2017) (module docstring); returns (du, lambda)."""
    lam = surface_lambda(moment)
    norm2 = jnp.sum(grad_sum * grad_sum, axis=-1, keepdims=True)
    tiny = jnp.finfo(du.dtype).tiny
    n = -grad_sum / jnp.sqrt(jnp.where(norm2 > tiny, norm2, 1.0)) * (norm2 > tiny)
    tangential = du - jnp.sum(du * n, axis=-1, keepdims=True) * n
    out = jnp.where((lam < SPLASH)[:, None], 0.0, jnp.where((lam <= SURFACE)[:, None], tangential, du))
    return out, lam


def gradient_correction(moment):
    """L_i = M_i^-1 where lambda_i > 0.75, else the identity [n, d, d]: the kernel-gradient correction of Bonet &
    Lok (1999, CMAME 180; the renormalisation of Randles & Libersky 1996) with the free-surface indicator as the
    switch. Inside the fluid L_i grad_i W_ij makes the SPH gradient exact for linear fields (on a lattice at
    h = 1.23 dx: L = I / 0.9968); at a free surface, on splashes and on rows without a moment (zero M) M_i is
    singular or nearly so and the uncorrected kernel is kept."""
    eye = jnp.eye(moment.shape[-1], dtype=moment.dtype)
    inside = (surface_lambda(moment) > SURFACE)[:, None, None]
    return jnp.where(inside, inverse(jnp.where(inside, moment, eye)), eye)


def free_surface_terms() -> tuple:
    """The two sums the free-surface rule reads (put them beside ``ShiftingVelocity`` in the transport stage)."""
    return (PositionMoment(), KernelGradient())
