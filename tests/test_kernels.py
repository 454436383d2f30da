"""Smoothing kernels: normalisation, compact support, derivatives, antisymmetry, finite gradients.

Every kernel x dimension it supports (cubic spline and quintic in 1D/2D/3D, Wendland C2 in 2D/3D).
"""

from __future__ import annotations

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from conftest import tol

from jsph.kernels import CubicSpline, QuinticSpline, WendlandC2

KERNELS = [CubicSpline(), WendlandC2(), QuinticSpline()]
CASES = [(k, d) for k in KERNELS for d in (1, 2, 3) if not (isinstance(k, WendlandC2) and d == 1)]
IDS = [f"{type(k).__name__}-{d}d" for k, d in CASES]

CASES_2D_3D = [pytest.param(k, d, id=i) for (k, d), i in zip(CASES, IDS, strict=True) if d > 1]


def _shell(dim):
    """Surface of the unit sphere in R^dim (2 in 1D: both directions)."""
    return {1: 2.0, 2: 2.0 * math.pi, 3: 4.0 * math.pi}[dim]


@pytest.mark.parametrize("kernel,dim", CASES, ids=IDS)
def test_radial_integral_is_one(kernel, dim):
    """int_{R^d} W dV = S_d int_0^{kappa h} W(r) r^(d-1) dr = 1 to round-off.

    The integrand is a polynomial of degree <= 7 on each piece [k h, (k+1) h], so 8-point
    Gauss-Legendre per piece is exact: any error is the normalisation constant's.
    """
    h = 0.37
    xg, wg = np.polynomial.legendre.leggauss(8)
    total = 0.0
    for k in range(int(kernel.support)):
        a, b = k * h, (k + 1) * h
        r = 0.5 * (b - a) * xg + 0.5 * (a + b)
        w = np.asarray(kernel.w(jnp.asarray(r), jnp.float64(h), dim))
        total += 0.5 * (b - a) * np.sum(wg * w * r ** (dim - 1))
    print(f"radial integral - 1 [{type(kernel).__name__} {dim}d]: {_shell(dim) * total - 1.0:.2e}")
    assert abs(_shell(dim) * total - 1.0) < 1e-12


@pytest.mark.parametrize("kernel,dim", CASES_2D_3D)
def test_lattice_sum_is_one(kernel, dim):
    """Cartesian sum of W over a fine offset lattice: sum_k W(|x_k - x0|) dx^d = 1 within 1e-6 (2D, 3D).

    This exercises W on vectors of distances exactly as the solver does (a particle's own
    summation density on a perfect lattice, at a resolution far finer than any scene).
    """
    h = 1.0
    dx = h / (60 if dim == 2 else 24)
    reach = kernel.support * h
    n = math.ceil(reach / dx) + 1
    axis = (np.arange(-n, n + 1) + 0.31) * dx  # offset so no lattice point sits on r = 0 or a breakpoint
    grid = np.meshgrid(*([axis] * dim), indexing="ij")
    r = np.sqrt(sum(g**2 for g in grid)).ravel()
    w = np.asarray(kernel.w(jnp.asarray(r), jnp.float64(h), dim))
    print(f"lattice sum - 1 [{type(kernel).__name__} {dim}d]: {w.sum() * dx**dim - 1.0:.2e}")
    assert abs(w.sum() * dx**dim - 1.0) < 1e-6


@pytest.mark.parametrize("kernel,dim", CASES, ids=IDS)
def test_compact_support_and_positivity(kernel, dim):
    h = 0.5
    q = jnp.linspace(0.0, kernel.support + 1.0, 4001)
    w = kernel.w(q * h, h, dim)
    dw = kernel.dw_dr(q * h, h, dim)
    inside = q < kernel.support
    assert bool(jnp.all(w[inside] > 0)), "W must be positive inside the support"
    assert bool(jnp.all(w[~inside] == 0)) and bool(jnp.all(dw[~inside] == 0)), (
        "W, W' must vanish for q >= support"
    )
    assert bool(jnp.all(dw <= 0)), "W is non-increasing in r"
    # exactly at the support edge
    assert float(kernel.w(kernel.support * h, h, dim)) == 0.0
    assert float(kernel.dw_dr(kernel.support * h, h, dim)) == 0.0


@pytest.mark.parametrize("kernel", KERNELS, ids=lambda k: type(k).__name__)
def test_shape_is_continuous_at_breakpoints(kernel):
    """f and f' continuous at q = 1, 2 (piecewise polynomials), f'(0) = 0."""
    for q0 in [q for q in (1.0, 2.0) if q < kernel.support]:
        lo, hi = jnp.float64(q0 - 1e-9), jnp.float64(q0 + 1e-9)
        scale = float(kernel._f(jnp.float64(0.0)))
        assert abs(float(kernel._f(lo) - kernel._f(hi))) < 1e-6 * scale
        assert abs(float(kernel._df(lo) - kernel._df(hi))) < 1e-6 * scale
    assert float(kernel._df(jnp.float64(0.0))) == 0.0


@pytest.mark.parametrize("kernel,dim", CASES, ids=IDS)
def test_derivatives_match_autodiff(kernel, dim):
    """dw_dr, dw_dh and grad_w equal jax.grad of w (float64, to round-off)."""
    h = jnp.float64(0.8)
    r = jnp.linspace(1e-3, kernel.support * 0.8 * 0.999, 301)
    ad_r = jax.vmap(jax.grad(lambda rr: kernel.w(rr, h, dim)))(r)
    np.testing.assert_allclose(kernel.dw_dr(r, h, dim), ad_r, rtol=1e-11, atol=1e-13)
    ad_h = jax.vmap(jax.grad(lambda hh, rr: kernel.w(rr, hh, dim)), in_axes=(None, 0))(h, r)
    np.testing.assert_allclose(kernel.dw_dh(r, h, dim), ad_h, rtol=1e-11, atol=1e-13)
    # vector gradient: grad_x W(|x|)
    rng = np.random.default_rng(dim)
    x = jnp.asarray(rng.uniform(-1.0, 1.0, (200, dim)) * kernel.support * h / math.sqrt(dim))

    def w_of_x(xx):
        return kernel.w(jnp.sqrt(jnp.sum(xx * xx)), h, dim)

    ad_x = jax.vmap(jax.grad(w_of_x))(x)
    rx = jnp.linalg.norm(x, axis=-1)
    np.testing.assert_allclose(kernel.grad_w(x, rx, h, dim), ad_x, rtol=1e-10, atol=1e-12)


@pytest.mark.parametrize("kernel,dim", CASES, ids=IDS)
@pytest.mark.parametrize("dtype", ["float32", "float64"])
def test_gradient_antisymmetry_exact(kernel, dim, dtype):
    """grad_i W_ij = -grad_j W_ji bit for bit (same h_ij, x_ji = -x_ij)."""
    rng = np.random.default_rng(7)
    dx = jnp.asarray(rng.normal(size=(500, dim)) * 0.6, dtype)
    h = jnp.asarray(rng.uniform(0.3, 0.9, 500), dtype)
    r = jnp.linalg.norm(dx, axis=-1)
    g_ij = kernel.grad_w(dx, r, h, dim)
    g_ji = kernel.grad_w(-dx, jnp.linalg.norm(-dx, axis=-1), h, dim)
    assert g_ij.dtype == jnp.dtype(dtype)
    np.testing.assert_array_equal(np.asarray(g_ij), -np.asarray(g_ji))


@pytest.mark.parametrize("kernel,dim", CASES, ids=IDS)
def test_gradients_finite_at_origin_and_support(kernel, dim):
    """Values and derivatives (first and second) are finite at r = 0 and at r = kappa h;
    grad_w is exactly zero at r = 0 and its own derivative there is finite."""
    h = jnp.float64(0.5)
    for r0 in (0.0, kernel.support * 0.5):
        r0 = jnp.float64(r0)
        for fn in (lambda rr: kernel.w(rr, h, dim), lambda rr: kernel.dw_dr(rr, h, dim)):
            assert np.isfinite(float(fn(r0)))
            assert np.isfinite(float(jax.grad(fn)(r0)))
            assert np.isfinite(float(jax.grad(jax.grad(fn))(r0)))
        gh = jax.grad(lambda hh, r0=r0: kernel.w(r0, hh, dim))(h)
        assert np.isfinite(float(gh))
    x0 = jnp.zeros(dim)
    assert np.all(np.asarray(kernel.grad_w(x0, jnp.float64(0.0), h, dim)) == 0.0)

    # d/dx of grad_w(x, |x|) at x = 0 through a safe norm (the pair-geometry double-where)
    def gw(xx):
        r2 = jnp.sum(xx * xx)
        r = jnp.sqrt(jnp.where(r2 > 0, r2, 1.0)) * (r2 > 0)
        return jnp.sum(kernel.grad_w(xx, r, h, dim))

    assert np.all(np.isfinite(np.asarray(jax.grad(gw)(x0))))
    # and exactly at the support edge along an axis
    xs = jnp.zeros(dim).at[0].set(kernel.support * h)
    assert np.all(np.isfinite(np.asarray(jax.grad(gw)(xs))))


@pytest.mark.parametrize("kernel,dim", CASES, ids=IDS)
def test_kernel_scales_like_h_to_minus_d(kernel, dim):
    """W(r, h) = h^-d W(r/h, 1): the same shape at every h (needed for variable h)."""
    q = jnp.linspace(0.0, kernel.support, 50)
    for h in (0.01, 0.5, 3.0):
        np.testing.assert_allclose(
            kernel.w(q * h, h, dim) * h**dim, kernel.w(q, 1.0, dim), rtol=1e-12, atol=1e-15
        )


def test_wendland_has_no_1d_form():
    with pytest.raises(ValueError, match="dim must be 2 or 3"):
        WendlandC2().w(jnp.float64(0.1), 1.0, 1)


@pytest.mark.parametrize("kernel", KERNELS, ids=lambda k: type(k).__name__)
def test_default_h_ratio_gives_about_21_neighbours_2d(kernel):
    """Support radius kappa * h_ratio * dx covers ~21 lattice neighbours in 2D (Shi et al. 2017: h = 1.23 dx)."""
    n = 8
    ax = np.arange(-n, n + 1)
    gx, gy = np.meshgrid(ax, ax)
    r = np.hypot(gx, gy).ravel()
    count = int(np.sum((r > 0) & (r < kernel.support * kernel.default_h_ratio)))
    assert 20 <= count <= 28, count


@pytest.mark.parametrize("dtype", ["float32", "float64"])
def test_kernel_keeps_dtype(dtype):
    r = jnp.linspace(0, 2, 5, dtype=dtype)
    for k in KERNELS:
        assert k.w(r, jnp.asarray(1.0, dtype), 2).dtype == jnp.dtype(dtype)
        assert k.dw_dr(r, jnp.asarray(1.0, dtype), 2).dtype == jnp.dtype(dtype)
    assert tol(dtype)["eps"] > 0
