"""Surface tension: the continuum surface force (Brackbill, Kothe & Zemach 1992) from a colour function, with
the density-weighted colour gradient and the reproducing-divergence curvature of Adami, Hu & Adams (2010,
JCP 229:5011, eqs. 7, 13-15), in the seed's variable-h pair form (h_ij, grad_i W_ij).

Colour: c = 0 for the liquid (material 0), c = 1 for every other material (the light phase).
1. colour gradient (an auxiliary field, ``ColourGradient``), summed over fluid neighbours:
       n_i = grad c_i = (1/V_i) sum_j (V_i^2 + V_j^2) rho_i / (rho_i + rho_j) (c_j - c_i) grad_i W_ij
   (Adami et al. 2010 eq. 7 written for the jump c_j - c_i: zero away from the interface; the weight
   rho_i/(rho_i + rho_j) puts the interface on the heavy side, so a light particle is not given the
   force of the liquid's mass);
2. curvature (``CurvatureSums``; a normal is "valid" where |n_i| h_i > eps):
       div n^_i = d sum_j phi_ij V_j (n^_j - n^_i) . grad_i W_ij / sum_j phi_ij V_j r_ij |grad_i W_ij|,
       kappa_i = - div n^_i,    phi_ij = 1 if both normals are valid
   The denominator is the same sum applied to x (whose divergence is d): it corrects the truncated and
   irregular (graded, variable-h) neighbourhoods that the plain SPH divergence gets wrong;
3. force per unit volume F_i = sigma kappa_i n_i, dv_i/dt += F_i / rho_i (``scheme.multiphase.SurfaceForce``).
For a circle of radius R (light phase inside) n points inwards, kappa = (d - 1)/R and F compresses the bubble:
the pressure inside exceeds the outside by sigma (d - 1)/R (Laplace).
"""

from __future__ import annotations

from typing import ClassVar

import equinox as eqx
import jax.numpy as jnp

from .term import AbstractTerm, dot

COLOUR_GRADIENT = "colour_gradient"
CURVATURE_SUMS = "curvature_sums"


def colour(material):
    """c = 0 for material 0 (the liquid), 1 for any other material."""
    return (material != 0).astype(jnp.float32)


def colour_gradient(pi, pj, g):
    """One pair's contribution to n_i = grad c_i, shape [d] (Adami et al. 2010 eq. 7, jump form)."""
    vi, vj = pi.m / pi.rho, pj.m / pj.rho
    jump = (colour(pj.material) - colour(pi.material)).astype(g.grad_w.dtype)
    return (vi * vi + vj * vj) / vi * pi.rho / (pi.rho + pj.rho) * jump * g.grad_w


def unit_normal(n, h, eps):
    """(n / |n|, valid) with valid = |n| h > eps (a normal far from the interface is noise)."""
    s = jnp.sum(n * n, axis=-1)
    norm = jnp.sqrt(jnp.where(s > 0, s, 1.0))
    valid = (jnp.sqrt(jnp.where(s > 0, s, 0.0)) * h > eps).astype(n.dtype)
    return n / norm[..., None] * valid[..., None], valid


def curvature_sums(pi, pj, g, eps):
    """One pair's (numerator, denominator) of the reproducing divergence of n^ (Adami et al. 2010 eq. 15), [2]."""
    ni, vi_ok = unit_normal(pi.aux[COLOUR_GRADIENT], pi.h, eps)
    nj, vj_ok = unit_normal(pj.aux[COLOUR_GRADIENT], pj.h, eps)
    phi = vi_ok * vj_ok
    vj = pj.m / pj.rho
    gw = g.grad_w
    s = jnp.sum(gw * gw)
    gnorm = jnp.sqrt(jnp.where(s > 0, s, 1.0)) * (s > 0)  # double-where: finite gradients where grad W = 0
    num = phi * vj * dot(nj - ni, gw)
    den = phi * vj * g.r * gnorm
    return jnp.stack([num, den])


def curvature(sums, n, h, dim: int, eps):
    """kappa_i = -d num/den where the normal is valid and den > 0, else 0."""
    _, ok = unit_normal(n, h, eps)
    num, den = sums[..., 0], sums[..., 1]
    has = (den > 0) & (ok > 0)
    return jnp.where(has, -dim * num / jnp.where(has, den, 1.0), 0.0)


class ColourGradient(AbstractTerm):
    """n_i = grad c_i (Adami, Hu & Adams 2010 eq. 7, density-weighted jump form); fluid neighbours."""

    produces: ClassVar[str] = COLOUR_GRADIENT
    neighbours: ClassVar[str] = "fluid"

    def pair(self, pi, pj, g, params):
        return colour_gradient(pi, pj, g)


class CurvatureSums(AbstractTerm):
    """Numerator and denominator of the reproducing divergence of the unit normal (Adami et al. 2010 eq. 15);
    fluid neighbours with a valid normal (|n| h > ``eps``)."""

    produces: ClassVar[str] = CURVATURE_SUMS
    neighbours: ClassVar[str] = "fluid"
    eps: float = eqx.field(static=True, default=0.01)

    def pair(self, pi, pj, g, params):
        return curvature_sums(pi, pj, g, self.eps)
