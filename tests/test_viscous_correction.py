"""Laplacian-corrected laminar viscosity (``physics.viscous_correction.CorrectedLaminarViscosity``).

* one right-hand side on a jittered block with free faces plus an isolated particle equals a NumPy double loop
  written from the formula: tr B_i = sum_j V_j F_ij r_ij^2, s_i = d / tr B_i where lambda_i > 0.75 else 1,
  sum_j (s_i + s_j)/2 m_j (mu_i + mu_j) x_ij . grad W / (rho_i rho_j (r^2 + 0.01 h^2)) v_ij (float64, 1e-10);
* the pair value is antisymmetric between fluid particles: sum_i m_i a_i = 0 to round-off (linear momentum);
* a quadratic velocity field on a lattice: where the neighbours' supports are full the corrected term is
  nu lap v exactly (B_i is isotropic on a square lattice, so d / tr B_i removes it); the plain Morris operator
  is 1.35 % weak there (tr B / d = 0.9865 at h = 1.23 dx) and must fail the same tolerance.
"""

from __future__ import annotations

import jax.numpy as jnp
import numpy as np
from _cubic import cubic_grad as _grad

from jsph.geometry import lattice
from jsph.layout import Layout
from jsph.neighbors import AllPairs
from jsph.params import Params
from jsph.physics import Continuity, CorrectedLaminarViscosity, LaminarViscosity
from jsph.physics.free_surface import SURFACE
from jsph.scheme import Scheme, wcsph_stages
from jsph.space import Box
from jsph.state import Particles

H_RATIO = 1.23
MU = 0.01


def _reference(x, v, m, h):
    """Accelerations and s_i from the module docstring's formula (rho = 1, mu = MU for every particle)."""
    n = len(x)
    M, tr = np.zeros((n, 2, 2)), np.zeros(n)
    for i in range(n):
        for j in range(n):
            xij, hij = x[i] - x[j], 0.5 * (h[i] + h[j])
            g, r2 = _grad(xij, hij), xij @ xij
            M[i] -= np.outer(xij, g) * m[j]
            tr[i] += m[j] * (-(xij @ g) / (r2 + 0.01 * hij**2)) * r2
    lam = np.array([np.linalg.eigvalsh(0.5 * (Mi + Mi.T))[0] for Mi in M])
    s = np.where(lam > SURFACE, 2.0 / np.where(tr > 0, tr, 1.0), 1.0)
    acc = np.zeros((n, 2))
    for i in range(n):
        for j in range(n):
            xij, hij = x[i] - x[j], 0.5 * (h[i] + h[j])
            f = m[j] * 2 * MU * (xij @ _grad(xij, hij)) / (xij @ xij + 0.01 * hij**2)
            acc[i] += 0.5 * (s[i] + s[j]) * f * (v[i] - v[j])
    return acc, lam, s


def _acceleration(x, v, m, spacing, term):
    n = len(x)
    box = Box(x.min(0) - 1.0, x.max(0) + 1.0)
    scheme = Scheme(box=box, layout=Layout.from_counts(n, 0), stages=wcsph_stages((Continuity(), term), walls=False))
    part = Particles.create(x, spacing=spacing, density=np.ones(n), mass=m, velocity=v, h_ratio=H_RATIO,
                            dtype=jnp.float64)
    # c0 = 1e4, rho = rho0 = 1: p = 0, so the pressure terms are absent and only the viscous term is measured
    params = Params.create(dim=2, h_ratio=H_RATIO, c0=1e4, rho0=1.0, viscosity=MU, dtype=jnp.float64)
    nbrs = AllPairs(box, kappa=2.0).allocate(part.position, part.h)
    _, d = scheme.rhs(part, nbrs, params, part.velocity, None)
    return np.asarray(d.acceleration)


def test_corrected_viscosity_matches_numpy():
    rng = np.random.default_rng(3)
    dx = 0.1
    x = np.vstack([lattice([0, 0], [1.0, 0.6], dx) + rng.uniform(-0.15, 0.15, (60, 2)) * dx, [[3.0, 3.0]]])
    n = len(x)
    spacing = dx * rng.uniform(0.97, 1.03, n)
    m = spacing**2 * rng.uniform(0.95, 1.05, n)
    v = rng.normal(size=(n, 2))
    got = _acceleration(x, v, m, spacing, CorrectedLaminarViscosity())
    want, lam, s = _reference(x, v, m, H_RATIO * spacing)
    assert (lam > SURFACE).sum() >= 10 and (lam <= SURFACE).sum() >= 10  # both branches of s
    assert np.ptp(s[lam > SURFACE]) > 0.02  # jittered: s varies from particle to particle
    np.testing.assert_allclose(got, want, rtol=1e-10, atol=1e-12 * np.abs(want).max())
    momentum = np.abs((m[:, None] * got).sum(0)).max() / np.abs(m[:, None] * got).sum(0).max()
    assert momentum < 1e-13  # (s_i + s_j)/2 keeps the fluid pair value antisymmetric


def test_quadratic_velocity_is_exact_inside():
    dx = 0.05
    x = lattice([0, 0], [1.0, 1.0], dx)
    n = len(x)
    spacing, m = np.full(n, dx), np.full(n, dx * dx)
    v = np.stack([x[:, 1] ** 2, 0.5 * x[:, 0] ** 2], axis=1)  # lap v = (2, 1)
    corrected = _acceleration(x, v, m, spacing, CorrectedLaminarViscosity())
    plain = _acceleration(x, v, m, spacing, LaminarViscosity())
    deep = np.all((x > 0.3) & (x < 0.7), axis=1)  # the neighbours' supports are full too
    exact = MU * np.array([2.0, 1.0])  # nu lap v with rho = 1
    # a quadratic field has no higher Taylor terms and the lattice's odd moments vanish: exact to round-off
    np.testing.assert_allclose(corrected[deep], np.broadcast_to(exact, corrected[deep].shape), rtol=1e-9)
    weak = np.abs(plain[deep] / exact - 1).max()
    print(f"\nplain Morris operator: {weak:.4%} off (tr B / d on the lattice)")
    assert 0.01 < weak < 0.02  # negative control: 1.35 %, far outside the 1e-9 above
