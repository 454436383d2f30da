"""Kernel-gradient corrected pressure term (``physics.pressure.CorrectedPressureGradient``, Bonet & Lok 1999).

* one right-hand side on a jittered block with free faces plus an isolated particle equals a NumPy double loop
  written from the formula: M_i, lambda_i, L_i = M_i^-1 where lambda_i > 0.75 else I, and
  -sum_j m_j (p_i + p_j)/(rho_i rho_j) (L_i + L_j)/2 grad_i W_ij (float64, 1e-10);
* the pair value is antisymmetric: sum_i m_i a_i = 0 to round-off (linear momentum, float64);
* a linear pressure field on a lattice: at particles whose neighbours all have a full support the corrected
  term is -grad p / rho to 1e-6 (the volumes' variation at c0 = 1e4), the uncorrected one is 0.32 % weak (the lattice moment of the cubic
  spline at h = 1.23 dx; it must fail the same tolerance).
"""

from __future__ import annotations

import jax.numpy as jnp
import numpy as np
from _cubic import cubic_grad as _grad

from jsph.geometry import lattice
from jsph.layout import Layout
from jsph.neighbors import AllPairs
from jsph.params import Params
from jsph.physics import Continuity, CorrectedPressureGradient, PressureGradient
from jsph.physics.free_surface import SURFACE
from jsph.scheme import Scheme, wcsph_stages
from jsph.space import Box
from jsph.state import Particles

H_RATIO = 1.23


def _reference(x, rho, m, p, h):
    n = len(x)
    vol = m / rho
    M = np.zeros((n, 2, 2))
    for i in range(n):
        for j in range(n):
            M[i] -= np.outer(x[i] - x[j], _grad(x[i] - x[j], 0.5 * (h[i] + h[j]))) * vol[j]
    lam = np.array([np.linalg.eigvalsh(0.5 * (Mi + Mi.T))[0] for Mi in M])
    L = np.array([np.linalg.inv(Mi) if li > SURFACE else np.eye(2) for Mi, li in zip(M, lam)])
    acc = np.zeros((n, 2))
    for i in range(n):
        for j in range(n):
            g = _grad(x[i] - x[j], 0.5 * (h[i] + h[j]))
            acc[i] -= m[j] * (p[i] + p[j]) / (rho[i] * rho[j]) * (0.5 * (L[i] + L[j]) @ g)
    return acc, lam


def _acceleration(x, rho, m, spacing, term, c0):
    n = len(x)
    box = Box(x.min(0) - 1.0, x.max(0) + 1.0)
    scheme = Scheme(box=box, layout=Layout.from_counts(n, 0), stages=wcsph_stages((Continuity(), term), walls=False))
    part = Particles.create(x, spacing=spacing, density=rho, mass=m, h_ratio=H_RATIO, dtype=jnp.float64)
    params = Params.create(dim=2, h_ratio=H_RATIO, c0=c0, rho0=1.0, dtype=jnp.float64)
    nbrs = AllPairs(box, kappa=2.0).allocate(part.position, part.h)
    _, d = scheme.rhs(part, nbrs, params, part.velocity, None)  # dt = None: no density update; p = EOS(rho)
    return np.asarray(d.acceleration)


def _with_pressure(x, m, spacing, p, term, c0=10.0):
    """Acceleration with the given pressure field (rho from the inverse Tait EOS, gamma = 7, rho0 = 1)."""
    rho = (p * 7.0 / c0**2 + 1.0) ** (1.0 / 7.0)
    return _acceleration(x, rho, m, spacing, term, c0), rho


def test_corrected_pressure_matches_numpy():
    rng = np.random.default_rng(2)
    dx = 0.1
    x = np.vstack([lattice([0, 0], [1.0, 0.6], dx) + rng.uniform(-0.15, 0.15, (60, 2)) * dx, [[3.0, 3.0]]])
    n = len(x)
    spacing = dx * rng.uniform(0.97, 1.03, n)
    m = spacing**2 * rng.uniform(0.95, 1.05, n)
    p = 2.0 + rng.normal(size=n)
    got, rho = _with_pressure(x, m, spacing, p, CorrectedPressureGradient())
    want, lam = _reference(x, rho, m, p, H_RATIO * spacing)
    assert (lam > SURFACE).sum() >= 10 and (lam <= SURFACE).sum() >= 10  # both branches of L
    np.testing.assert_allclose(got, want, rtol=1e-10, atol=1e-12 * np.abs(want).max())
    momentum = np.abs((m[:, None] * got).sum(0)).max() / np.abs(m[:, None] * got).sum(0).max()
    assert momentum < 1e-13  # the (L_i + L_j)/2 pair value is antisymmetric


def test_linear_pressure_is_exact_inside():
    dx = 0.05
    x = lattice([0, 0], [1.0, 1.0], dx)
    n = len(x)
    spacing = np.full(n, dx)
    m = spacing**2
    grad_p = np.array([0.3, -0.7])
    p = 1.0 + x @ grad_p
    # c0 = 1e4: rho = 1 + O(p / c0^2) = 1 + O(1e-8), so the volumes m / rho are the lattice's to 1e-8 and the
    # symmetric form's zeroth-order term 2 p_i L_i sum_j V_j grad W_ij (zero on a lattice of equal volumes)
    # stays at that level: tolerance 1e-6
    corrected, rho = _with_pressure(x, m, spacing, p, CorrectedPressureGradient(), c0=1e4)
    plain, _ = _with_pressure(x, m, spacing, p, PressureGradient(), c0=1e4)
    deep = np.all((x > 0.3) & (x < 0.7), axis=1)  # the neighbours' supports are full too
    exact = -grad_p[None, :] / rho[deep, None]
    np.testing.assert_allclose(corrected[deep], exact, rtol=1e-6)
    weak = np.abs(plain[deep] / exact - 1).max()
    print(f"\nuncorrected: {weak:.4%} off (the lattice moment)")
    assert 0.002 < weak < 0.005  # negative control: 0.32 %, far outside the 1e-6 above
