"""The free-surface rule of the delta+-SPH shift (``jsph/physics/free_surface.py``, Sun et al. 2017).

* a jittered block of fluid with free faces plus one isolated particle: the shift of one right-hand side equals
  a NumPy implementation of the rule written here from the formulas (the Sun et al. 2017 shift sum, M_i, g_i,
  lambda_i from numpy.linalg.eigvalsh, the three branches; float64, 1e-10), and every branch is exercised;
* a perfect lattice with a flat free surface: lambda = 0.9968 inside (the cubic spline's lattice moment at
  h = 1.23 dx), lambda in [0.4, 0.75] on the top row with the outward normal (0, 1), and the top row's shift
  has no normal component, where the shift without the rule points out of the fluid (the swelling it prevents).
"""

from __future__ import annotations

import math

import jax.numpy as jnp
import numpy as np
from _cubic import cubic_grad as _grad
from _cubic import cubic_w as _w

from jsph.geometry import lattice
from jsph.layout import Layout
from jsph.neighbors import AllPairs
from jsph.params import Params
from jsph.physics import Continuity, PressureGradient
from jsph.physics.ale import ale_shifting_terms
from jsph.physics.free_surface import SPLASH, SURFACE
from jsph.scheme import Scheme, wcsph_stages
from jsph.space import Box
from jsph.state import Particles

MA, C0, H_RATIO, DT = 0.1, 10.0, 1.23, 1e-3


def _reference(x, rho, m, h):
    """(du after the rule, du before, lambda) by double loops."""
    n = len(x)
    vol = m / rho
    du, g, M = np.zeros((n, 2)), np.zeros((n, 2)), np.zeros((n, 2, 2))
    for i in range(n):
        w_dx = _w(h[i] / H_RATIO, h[i])
        for j in range(n):
            xij = x[i] - x[j]
            hij = 0.5 * (h[i] + h[j])
            gw = _grad(xij, hij)
            du[i] += (1 + 0.2 * (_w(np.linalg.norm(xij), hij) / w_dx) ** 4) * gw * vol[j]
            g[i] += gw * vol[j]
            M[i] -= np.outer(xij, gw) * vol[j]
        du[i] *= -MA * C0 * (2 * h[i]) ** 2 / h[i]
    lam = np.array([np.linalg.eigvalsh(0.5 * (Mi + Mi.T))[0] for Mi in M])
    out = du.copy()
    for i in range(n):
        if lam[i] < SPLASH:
            out[i] = 0.0
        elif lam[i] <= SURFACE:
            nrm = -g[i] / np.linalg.norm(g[i])
            out[i] = du[i] - (du[i] @ nrm) * nrm
    return out, du, lam


def _shift(x, rho, m, spacing, free_surface=True):
    n = len(x)
    box = Box(x.min(0) - 1.0, x.max(0) + 1.0)
    terms = (Continuity(), PressureGradient(), *ale_shifting_terms(free_surface=free_surface))
    scheme = Scheme(box=box, layout=Layout.from_counts(n, 0), stages=wcsph_stages(terms, walls=False))
    p = Particles.create(x, spacing=spacing, density=rho, mass=m, h_ratio=H_RATIO, dtype=jnp.float64)
    params = Params.create(dim=2, h_ratio=H_RATIO, c0=C0, rho0=1.0, shifting=MA, dtype=jnp.float64)
    nbrs = AllPairs(box, kappa=2.0).allocate(p.position, p.h)
    _, d = scheme.rhs(p, nbrs, params, p.velocity, jnp.float64(DT))
    return np.asarray(d.shift) / DT


def test_free_surface_rule_matches_numpy():
    rng = np.random.default_rng(1)
    dx = 0.1
    x = lattice([0, 0], [1.0, 0.6], dx) + rng.uniform(-0.15, 0.15, (60, 2)) * dx
    x = np.vstack([x, [[3.0, 3.0]]])  # an isolated particle: lambda = 0
    n = len(x)
    spacing = dx * rng.uniform(0.97, 1.03, n)
    rho = 1.0 + 0.01 * rng.normal(size=n)
    m = spacing**2 * rng.uniform(0.95, 1.05, n)
    got = _shift(x, rho, m, spacing)
    want, raw, lam = _reference(x, rho, m, H_RATIO * spacing)
    branches = [(lam < SPLASH).sum(), ((lam >= SPLASH) & (lam <= SURFACE)).sum(), (lam > SURFACE).sum()]
    print("\nparticles per branch (splash, surface, inside):", branches)
    assert min(branches) >= 1  # every branch of the rule is exercised
    assert np.abs(raw - want).max() > 1e-3 * np.abs(raw).max()  # the rule changes something worth testing
    np.testing.assert_allclose(got, want, rtol=1e-10, atol=1e-12 * np.abs(want).max())


def test_flat_surface_keeps_the_tangential_shift_only():
    dx = 0.05
    x = lattice([0, 0], [1.0, 0.5], dx)  # 20 x 10 particles, free on every face
    n = len(x)
    spacing, rho = np.full(n, dx), np.ones(n)
    m = spacing**2
    with_rule = _shift(x, rho, m, spacing)
    without = _shift(x, rho, m, spacing, free_surface=False)
    _, _, lam = _reference(x, rho, m, H_RATIO * spacing)
    top = np.isclose(x[:, 1], x[:, 1].max()) & (x[:, 0] > 0.2) & (x[:, 0] < 0.8)
    inside = (x[:, 0] > 0.2) & (x[:, 0] < 0.8) & (x[:, 1] > 0.15) & (x[:, 1] < 0.35)
    print(f"\nlambda inside {lam[inside].min():.5f}, top row {lam[top].min():.4f}-{lam[top].max():.4f}")
    assert np.allclose(lam[inside], 0.9968, atol=5e-4)  # the lattice moment at h = 1.23 dx
    assert np.all((lam[top] >= SPLASH) & (lam[top] <= SURFACE))
    assert np.all(without[top, 1] > 1e-3 * np.abs(without).max())  # without the rule: outwards (swelling)
    np.testing.assert_allclose(with_rule[top, 1], 0.0, atol=1e-12 * np.abs(without).max())
    np.testing.assert_allclose(with_rule[top, 0], without[top, 0], rtol=1e-12, atol=1e-14)  # tangential kept
    np.testing.assert_array_equal(with_rule[inside], without[inside])  # untouched inside


def test_dam_break_consistent_shift_keeps_the_particles_regular():
    """``dam_break --set shifting=consistent`` (a/10, T ~ 2): the fluid's nearest-neighbour distance stays near
    dx (mean > 0.9 dx, std < 0.08 dx; measured 0.970 / 0.041 on the Riemann default, 0.971 / 0.038 on the standard
    scheme) where the unshifted default pairs its particles (measured 0.765 / 0.147, standard 0.755 / 0.146: it
    must fail the same bound), and the surge front moves by less than 5 % (measured 1.7 %, standard 2 %;
    docs/validation.md, "Stability over schemes")."""
    from scipy.spatial import cKDTree

    import jsph

    a = 0.05715
    dx = a / 10
    out = {}
    for shifting in ("consistent", "none"):
        scene = jsph.make_scene("dam_break", dx=dx, shifting=shifting, t_end=2.0 / math.sqrt(2 * 9.81 / a))
        final = jsph.rollout(scene, n_steps=int(math.ceil(scene.t_end / scene.dt))).final
        x = np.asarray(final.position[: scene.scheme.n_fluid], np.float64)
        d = cKDTree(x).query(x, k=2)[0][:, 1] / dx
        out[shifting] = (d.mean(), d.std(), x[x[:, 1] < 3 * dx, 0].max())
    print("\n(mean, std of d_nn / dx, front x):", out)
    regular = lambda m, s: m > 0.9 and s < 0.08
    assert regular(*out["consistent"][:2])
    assert not regular(*out["none"][:2])  # negative control: the unshifted scheme pairs its particles
    assert abs(out["consistent"][2] / out["none"][2] - 1) < 0.05


def test_closed_forms_match_lapack():
    """lambda (smallest eigenvalue of the symmetric part) and the 2 x 2 / 3 x 3 inverse of
    ``physics/free_surface.py`` are closed forms (a batched LAPACK call per small matrix is slower than the pair
    sums on a CPU); they equal numpy.linalg to round-off, degenerate (isotropic) matrices included."""
    from jsph.physics.free_surface import surface_lambda
    from jsph.physics.small_matrix import inverse

    rng = np.random.default_rng(3)
    for d in (2, 3):
        m = rng.normal(size=(300, d, d)) + 3 * np.eye(d)
        m[:5] = 0.9968 * np.eye(d)  # the lattice moment: a double (triple) eigenvalue
        lam = np.asarray(surface_lambda(jnp.asarray(m)))
        ref = np.linalg.eigvalsh(0.5 * (m + np.swapaxes(m, 1, 2)))[:, 0]
        np.testing.assert_allclose(lam, ref, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(np.asarray(inverse(jnp.asarray(m))), np.linalg.inv(m), rtol=1e-9, atol=1e-11)
