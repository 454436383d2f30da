"""The difference-form pressure gradient (``physics.pressure.DifferencePressureGradient``) against a NumPy
loop written from its docstring, and the property it is there for: a uniform pressure exerts no force on a
disordered particle set, whatever its level (the symmetric form's zero-order error grows with the level).
Float64 throughout; the tolerances are round-off bounds (1e-12 relative) except where stated."""

from __future__ import annotations

import jax.numpy as jnp
import numpy as np
from conftest import evaluate
from test_physics_reference import _grad, _tait

from jsph import Layout, Scheme, wcsph_stages
from jsph.geometry import lattice
from jsph.neighbors import AllPairs
from jsph.params import Params
from jsph.physics import DifferencePressureGradient, PressureGradient
from jsph.space import Box
from jsph.state import FLUID, Particles

RHO0, C0, GAMMA = 1.0, 10.0, 7.0


def _cloud(n_side=9, seed=5, jitter=0.2):
    """A jittered periodic unit square, variable spacing (so variable h), densities around rho0."""
    rng = np.random.default_rng(seed)
    dx = 1.0 / n_side
    x = np.mod(lattice([0, 0], [1, 1], dx) + rng.uniform(-jitter, jitter, (n_side**2, 2)) * dx, 1.0)
    spacing = dx * rng.uniform(0.95, 1.05, len(x))
    rho = RHO0 * (1 + 0.01 * rng.normal(size=len(x)))
    return x, spacing, rho, spacing**2 * rho


def _acc(term, x, spacing, rho, m, background):
    n = len(x)
    box = Box([0, 0], [1, 1], periodic=(True, True))
    scheme = Scheme(box=box, layout=Layout.from_counts(n, 0), stages=wcsph_stages((term,), walls=False))
    params = Params.create(dim=2, c0=C0, rho0=RHO0, gamma=GAMMA, background_pressure=background, dtype=jnp.float64)
    p = Particles.create(x, spacing=spacing, density=rho, mass=m, velocity=np.zeros_like(x),
                         kind=np.full(n, FLUID), dtype=jnp.float64)
    nbrs = AllPairs(box, kappa=2.0).allocate(p.position, p.h)
    p2, acc, _, _ = evaluate(scheme, p, nbrs, params, p.velocity, None)
    return np.asarray(acc), np.asarray(p2.pressure), np.asarray(p2.h)


def test_difference_form_matches_numpy_loop():
    """-(1/rho_i) sum_j (m_j / rho_j) (p_j - p_i) grad_i W(r_ij, (h_i + h_j)/2), minimum-image pairs."""
    x, spacing, rho, m = _cloud()
    acc, p, h = _acc(DifferencePressureGradient(), x, spacing, rho, m, background=2.0)
    np.testing.assert_allclose(p, _tait(rho, RHO0, C0, GAMMA, 2.0), rtol=1e-13)
    ref = np.zeros_like(x)
    for i in range(len(x)):
        for j in range(len(x)):
            dd = x[i] - x[j]
            dd -= np.round(dd)
            hij = 0.5 * (h[i] + h[j])
            if j != i and np.linalg.norm(dd) < 2 * hij:
                ref[i] -= m[j] * (p[j] - p[i]) / (rho[i] * rho[j]) * _grad(dd, hij)
    np.testing.assert_allclose(acc, ref, rtol=1e-10, atol=1e-12 * np.abs(ref).max())


def test_uniform_pressure_exerts_no_force_on_disordered_particles():
    """rho = rho0 everywhere: p = p_b uniform. The difference form gives exactly zero; the symmetric form
    gives p_b times the set's disorder (measured ~1 / dx here: not small), growing linearly with p_b."""
    x, spacing, _, _ = _cloud(jitter=0.25)
    rho = np.full(len(x), RHO0)
    m = spacing**2 * rho
    for pb in (1.0, 100.0):
        acc, p, _ = _acc(DifferencePressureGradient(), x, spacing, rho, m, background=pb)
        assert np.all(p == pb)
        assert np.all(acc == 0.0), np.abs(acc).max()
    sym1 = _acc(PressureGradient(), x, spacing, rho, m, background=1.0)[0]
    sym100 = _acc(PressureGradient(), x, spacing, rho, m, background=100.0)[0]
    print(f"\nsymmetric form, uniform p_b = 1: max |a| = {np.abs(sym1).max():.3g}")
    assert np.abs(sym1).max() > 0.1  # the zero-order error the difference form removes
    np.testing.assert_allclose(sym100, 100 * sym1, rtol=1e-9)


def test_difference_form_does_not_see_the_pressure_level():
    """The same density field with background pressures 0 and 1e3 (rho0 c0^2 / gamma = 14): the difference
    form's accelerations agree to round-off of the level (1e3 * 1e-16 / the pressure differences ~ 1e-11),
    the symmetric form's differ by the level times the disorder."""
    x, spacing, rho, m = _cloud()
    a0 = _acc(DifferencePressureGradient(), x, spacing, rho, m, background=0.0)[0]
    a1 = _acc(DifferencePressureGradient(), x, spacing, rho, m, background=1e3)[0]
    scale = np.abs(a0).max()
    assert np.abs(a1 - a0).max() < 1e-9 * scale, np.abs(a1 - a0).max() / scale
    s0 = _acc(PressureGradient(), x, spacing, rho, m, background=0.0)[0]
    s1 = _acc(PressureGradient(), x, spacing, rho, m, background=1e3)[0]
    assert np.abs(s1 - s0).max() > 10 * scale  # the level swamps the physical gradient in the symmetric form


def test_pressure_option_names_the_forms_of_the_map():
    """The scenes' ``pressure`` option (checked before the solver loads, so it spells the names itself) accepts
    exactly the keys of ``physics.pressure.PRESSURE_FORMS``, and each builds its own term."""
    from jsph.physics.pressure import PRESSURE_FORMS
    from jsph.scenes._options import pressure_form_option

    opt = pressure_form_option("symmetric")
    names = ("symmetric", "difference", "asymmetric", "")
    assert {n for n in names if opt.check(n)} == set(PRESSURE_FORMS)
    assert PRESSURE_FORMS["difference"] is DifferencePressureGradient and PRESSURE_FORMS["symmetric"] is PressureGradient
