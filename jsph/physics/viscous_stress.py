"""The full viscous stress of a fluid whose viscosity jumps (multiphase interfaces): two forms.

The viscous stress of an incompressible Newtonian fluid is tau = mu (grad v + grad v^T) = 2 mu S, so

    div tau = div(mu grad v) + div(mu grad v^T),    [div(mu grad v^T)]_c = d_a (mu d_c v_a)
            = mu d_c (div v) + (d_a mu) (d_c v_a).

The Morris / Hu & Adams pair form (``physics/multiphase.py``, ``physics/viscosity.py``) is the first part only.
With one viscosity the second is mu grad(div v), ~0 in a (weakly) incompressible liquid, and dropping it is
the usual SPH choice. Where mu jumps (the Hysing bubble: 10 / 1) it is not small: it is the interface term
[mu] d_t v_n, without which the interface keeps the continuity of mu d v_t / d n instead of the tangential
stress mu (d v_t / d n + d v_n / d t) (Batchelor 1967, ch. 3; the condition the benchmark's finite-element
codes solve, Hysing et al. 2009). A rigid rotation shows it: it has no stress at all, but div(mu grad v) =
(grad mu . grad) v is a torque on the interface, resolution-independent (``tests/test_viscous_stress.py``).

**Velocity gradient** (both forms; two pair sums in the colour stage, ``scheme.multiphase``): over i's own
phase and the walls (ghost velocity ``v_visc``), with the kernel-gradient correction of Bonet & Lok (1999),

    S_i = sum_j V_j grad_i W_ij (x) (v_j - v_i),   M_i = sum_j V_j grad_i W_ij (x) (x_j - x_i),
    G_i = M_i^-1 S_i,   G[a, b] = d_a v_b,

exact for a linear field on each side of an interface (the other phase's velocity, whose gradient jumps, is
not mixed in); a row whose M is near singular keeps S_i (``MOMENT_FLOOR``).

**Two-pass form** (``viscous_stress="full"``): the Laplacian pair plus ``TransposedViscousStress``,
    m_i dv_i/dt += sum_j 2 V_i V_j (T_i + T_j) / 2 . grad_i W_ij,   T = mu G^T, (T)_ca = mu d_c v_a,
a symmetric divergence (the SPH form of Monaghan 2005, Rep. Prog. Phys. 68, in volume form); walls carry
T = 0 (their traction of this part, mu d_t v_n and mu d_n v_n = -mu d_t v_t, vanishes at a no-slip wall).
Its interface jump is the arithmetic one, so it cancels the Laplacian part's rigid-rotation torque only with
the arithmetic pair mean, which overstates the coupling of a layered shear by (mu_1 + mu_2)^2 / (4 mu_1 mu_2)
(3x at 10 / 1).

**Rotation-free form** (``viscous_stress="rotation_free"``, ``RotationFreeViscosity``): one pass, twice the Hu
& Adams pair on the velocity difference less the pair's mean rotation,

    w_ij = v_i - v_j - A_ij x_ij,   A_ij = (A_i + A_j) / 2,   A = (G^T - G) / 2 (the rotation part of grad v),
    m_i dv_i/dt = sum_j 2 eta_ij 2 V_i V_j w_ij (x_ij . grad_i W_ij) / (r_ij^2 + 0.01 h_ij^2),

(walls: A_j = A_i). Derived here: with the Morris sum's moments (sum_j V_j F_ij x x = I, F the Morris weight)
the mean rotation contributes -d_b A_ab = -(lap v - grad div v)_a / 2, so the sum is (lap v + grad div v) / 2
for one viscosity, twice it div(mu (grad v + grad v^T)). A rigid rotation gives w = 0 pair by pair (exact, as
G is); across a layered shear the pair difference less the mean rotation is half the strain's, whose flux the
harmonic eta_ij carries as the series conductance of the two layers (converging with dx; the Laplacian form's
own accuracy there). w_ji = -w_ij, so the pair value is antisymmetric apart from 1 / m_i (linear momentum
conserved exactly). Cost: the two gradient sums share the colour stage's gather; one more [d, d] gather in
the force stage.
"""

from __future__ import annotations

from typing import ClassVar

import equinox as eqx
import jax.numpy as jnp

from .multiphase import MultiphaseViscosity, check_volumes, pair_volumes, viscous_pair_factor
from .small_matrix import inverse, smallest_eigenvalue
from .term import AbstractTerm, dot

#: aux of the gradient stage: G_i = grad v_i [N, d, d], G[a, b] = d_a v_b
VELOCITY_GRADIENT = "velocity_gradient"
#: its two pair sums (one phase and the walls): sum_j V_j grad_i W_ij (x) (v_j - v_i) and the moment M_i
VELOCITY_GRADIENT_SUMS = "velocity_gradient_sums"
PHASE_MOMENT = "phase_moment"
#: the moment's smallest eigenvalue below which the row keeps the uncorrected sum (a lone particle of a phase)
MOMENT_FLOOR = 0.2


def phase_mask(pi, pj):
    """1 for a wall neighbour or a fluid neighbour of i's own material, else 0."""
    same = (pi.material == pj.material).astype(pj.fluid.dtype)
    return (1.0 - pj.fluid) + pj.fluid * same


def phase_velocity_gradient_sum(pi, pj, g):
    """One pair's V_j grad_i W_ij (x) (v_j - v_i) [d, d] over i's own phase and the walls (ghost velocity)."""
    return phase_mask(pi, pj) * velocity_gradient(pi, pj, g)


def phase_moment(pi, pj, g):
    """One pair's V_j grad_i W_ij (x) (x_j - x_i) [d, d] over i's own phase and the walls."""
    return -phase_mask(pi, pj) * (pj.m / pj.rho) * g.grad_w[:, None] * g.dx[None, :]


def corrected_gradient(sums, moment):
    """G_i = M_i^-1 S_i [n, d, d] (the kernel-gradient correction of Bonet & Lok 1999 on one phase's truncated
    support: exact for a linear velocity on each side of an interface); rows whose moment is near singular
    (smallest eigenvalue of its symmetric part <= ``MOMENT_FLOOR``) keep S_i."""
    eye = jnp.eye(moment.shape[-1], dtype=moment.dtype)
    ok = (smallest_eigenvalue(moment) > MOMENT_FLOOR)[:, None, None]
    inv = inverse(jnp.where(ok, moment, eye))
    return jnp.where(ok, jnp.einsum("nac,ncb->nab", inv, sums), sums)


def velocity_gradient(pi, pj, g):
    """One pair's contribution V_j grad_i W_ij (x) (v_j - v_i) to G_i = grad v_i, shape [d, d] (ghost velocity
    of walls: ``v_visc``)."""
    vj = pj.m / pj.rho
    return vj * g.grad_w[:, None] * (pj.v_visc - pi.v_visc)[None, :]


def transposed_viscous_stress(pi, pj, g, volumes: str = "product"):
    """One pair's acceleration on i from div(mu grad v^T), shape [d] (module docstring, pass 2)."""
    vi, vj = pi.m / pi.rho, pj.m / pj.rho
    ti = pi.mu * pi.aux[VELOCITY_GRADIENT]
    tj = pj.mu * pj.aux[VELOCITY_GRADIENT]
    # (T g)_c = sum_a mu G[c, a] g_a: the row-wise product of G with grad W
    return 0.5 * pair_volumes(vi, vj, volumes) / pi.m * dot(ti + tj, g.grad_w)


def rotation_free_viscosity(pi, pj, g, mean: str = "harmonic", volumes: str = "product"):
    """One pair's acceleration on i from div(mu (grad v + grad v^T)) in one pass: twice the Hu & Adams pair
    (``multiphase_viscosity``) on the velocity difference less the pair's mean rotation, shape [d] (module
    docstring, "rotation-free form"). Wall neighbours (no gradient of their own) take the fluid row's."""
    factor = viscous_pair_factor(pi, pj, g, mean, volumes)
    gi = pi.aux[VELOCITY_GRADIENT]
    gj = jnp.where(pj.fluid > 0, pj.aux[VELOCITY_GRADIENT], gi)
    g_mean = 0.5 * (gi + gj)  # G[a, b] = d_a v_b; the rotation A = (G^T - G) / 2, A x = (G^T x - G x) / 2
    rotation = 0.5 * (jnp.sum(g_mean * g.dx[:, None], axis=0) - dot(g_mean, g.dx))
    return 2.0 * factor * (pi.v_visc - pj.v_visc - rotation)


class TransposedViscousStress(AbstractTerm):
    """div(mu grad v^T) / rho as sum_j 2 V_i V_j (T_i + T_j) / 2 . grad_i W_ij / m_i, T = mu grad v^T (module
    docstring); every neighbour (walls: T = 0); reads ``VELOCITY_GRADIENT``. ``volumes`` as
    ``MultiphasePressure``."""

    produces: ClassVar[str] = "acceleration"
    neighbours: ClassVar[str] = "all"
    reads: ClassVar[tuple[str, ...]] = (VELOCITY_GRADIENT,)
    volumes: str = eqx.field(static=True, default="product")

    def __check_init__(self):
        check_volumes(self.volumes)

    def pair(self, pi, pj, g, params):
        return transposed_viscous_stress(pi, pj, g, self.volumes)


class RotationFreeViscosity(MultiphaseViscosity):
    """div(mu (grad v + grad v^T)) / rho in one pass: twice the Hu & Adams (2006) viscous pair on the velocity
    difference less the pair's mean rotation (module docstring); every neighbour (walls: ghost velocity, the
    fluid row's gradient); reads ``VELOCITY_GRADIENT``. ``mean``, ``volumes`` as ``MultiphaseViscosity``."""

    reads: ClassVar[tuple[str, ...]] = (VELOCITY_GRADIENT,)

    def pair(self, pi, pj, g, params):
        return rotation_free_viscosity(pi, pj, g, self.mean, self.volumes)


class PhaseVelocityGradientSums(AbstractTerm):
    """sum_j V_j grad_i W_ij (x) (v_j - v_i) over i's own phase and the walls (``VELOCITY_GRADIENT_SUMS``)."""

    produces: ClassVar[str] = VELOCITY_GRADIENT_SUMS
    neighbours: ClassVar[str] = "all"

    def pair(self, pi, pj, g, params):
        return phase_velocity_gradient_sum(pi, pj, g)


class PhaseMoment(AbstractTerm):
    """M_i = sum_j V_j grad_i W_ij (x) (x_j - x_i) over i's own phase and the walls (``PHASE_MOMENT``)."""

    produces: ClassVar[str] = PHASE_MOMENT
    neighbours: ClassVar[str] = "all"

    def pair(self, pi, pj, g, params):
        return phase_moment(pi, pj, g)
