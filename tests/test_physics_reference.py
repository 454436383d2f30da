"""One right-hand side of the scheme against plain NumPy loops written from the documented formulas.

The reference below is an independent double loop over all particle pairs (brute force, no
neighbour list, own cubic spline), following the docstrings of ``jsph/physics/*.py`` and the
stage order of ``jsph/scheme.py`` / ``jsph.integrator.evaluate``:
continuity (+ delta-SPH with the Fourtakas hydrostatic term), Tait EOS, Adami et al. (2012) wall
pressure and no-slip ghost velocity, pressure + Monaghan artificial viscosity + Morris laminar
viscosity + gravity. Float64; agreement to ~1e-11 relative.
"""

from __future__ import annotations

import math

import jax.numpy as jnp
import numpy as np
import pytest
from conftest import evaluate, wcsph

from jsph.geometry import lattice
from jsph.kernels import CubicSpline
from jsph.neighbors import AllPairs
from jsph.params import Params
from jsph.space import Box
from jsph.state import FLUID, WALL, Particles

SIG2 = 10.0 / (7.0 * math.pi)


def _w(r, h):
    q = r / h
    f = np.where(q < 1, 1 - 1.5 * q**2 + 0.75 * q**3, np.where(q < 2, 0.25 * (2 - q) ** 3, 0.0))
    return SIG2 / h**2 * f


def _dw(r, h):
    q = r / h
    f = np.where(q < 1, -3 * q + 2.25 * q**2, np.where(q < 2, -0.75 * (2 - q) ** 2, 0.0))
    return SIG2 / h**3 * f


def _grad(xij, h):
    r = np.linalg.norm(xij)
    return np.zeros_like(xij) if r == 0 else _dw(r, h) / r * xij


def _tait(rho, rho0, c0, gamma, pb):
    return rho0 * c0**2 / gamma * ((rho / rho0) ** gamma - 1) + pb


def _tait_inv(p, rho0, c0, gamma, pb):
    return rho0 * max((p - pb) * gamma / (rho0 * c0**2) + 1, 1e-6) ** (1 / gamma)


def reference_rhs(x, v, rho, m, h, kind, prm, dt, no_slip=True, periodic_len=None):
    """NumPy loop version of ``evaluate`` (mean h_ij, all terms on). Returns (rho, p, acc)."""
    n, d = x.shape
    rho0, c0, gamma, pb, alpha, beta, mu, g, delta = (
        prm[k] for k in ("rho0", "c0", "gamma", "pb", "alpha", "beta", "mu", "g", "delta")
    )
    fl = kind == FLUID

    def disp(i, j):
        dd = x[i] - x[j]
        if periodic_len is not None:
            dd = dd - periodic_len * np.round(dd / periodic_len)
        return dd

    def pairs(i):
        for j in range(n):
            if j == i:
                continue
            dd = disp(i, j)
            r = np.linalg.norm(dd)
            hij = 0.5 * (h[i] + h[j])
            if r < 2 * hij:
                yield j, dd, r, hij

    p = np.where(fl, _tait(rho, rho0, c0, gamma, pb), 0.0)
    c = c0 * (rho / rho0) ** (0.5 * (gamma - 1))
    # continuity + delta-SPH (fluid rows), with the state before the step
    drho = np.zeros(n)
    for i in np.flatnonzero(fl):
        for j, dd, r, hij in pairs(i):
            gw = _grad(dd, hij)
            drho[i] += m[j] * rho[i] / rho[j] * np.dot(v[i] - v[j], gw)
            if fl[j] and delta > 0:
                xji = -dd
                cbar = 0.5 * (c[i] + c[j])
                bigb = rho0 * cbar**2 / gamma
                rho_h = rho0 * (max(1 + rho0 * np.dot(g, xji) / bigb, 1e-6) ** (1 / gamma) - 1)
                psi = 2 * ((rho[j] - rho[i]) - rho_h) * xji / (r**2 + 0.01 * hij**2)
                drho[i] += delta * hij * cbar * np.dot(psi, gw) * m[j] / rho[j]
    rho = rho.copy()
    rho[fl] += dt * drho[fl]
    p = np.where(fl, _tait(rho, rho0, c0, gamma, pb), p)
    # walls: Adami et al. (2012) extrapolation from fluid neighbours
    v_visc = v.copy()
    for w_ in np.flatnonzero(~fl):
        sw, spw, srx, svw = 0.0, 0.0, np.zeros(d), np.zeros(d)
        for j, dd, r, hij in pairs(w_):
            if not fl[j]:
                continue
            ww = _w(r, hij)
            sw += ww
            spw += p[j] * ww
            srx += rho[j] * dd * ww
            svw += v[j] * ww
        if sw > 0:
            p[w_] = (spw + np.dot(g, srx)) / sw
            vt = svw / sw
        else:
            p[w_] = 0.0
            vt = v[w_]
        v_visc[w_] = 2 * v[w_] - vt if no_slip else v[w_]
        rho[w_] = _tait_inv(p[w_], rho0, c0, gamma, pb)
    c = c0 * (rho / rho0) ** (0.5 * (gamma - 1))
    acc = np.zeros((n, d))
    for i in np.flatnonzero(fl):
        for j, dd, r, hij in pairs(i):
            gw = _grad(dd, hij)
            acc[i] += -m[j] * (p[i] + p[j]) / (rho[i] * rho[j]) * gw
            vij = v_visc[i] - v_visc[j]
            vr = np.dot(vij, dd)
            if vr < 0:
                muij = hij * vr / (r**2 + 0.01 * hij**2)
                pi_ij = (-alpha * 0.5 * (c[i] + c[j]) * muij + beta * muij**2) / (0.5 * (rho[i] + rho[j]))
                acc[i] += -m[j] * pi_ij * gw
            acc[i] += m[j] * (mu + mu) * np.dot(dd, gw) / (rho[i] * rho[j] * (r**2 + 0.01 * hij**2)) * vij
        acc[i] += g
    return rho, p, acc


def _tank(n_side=8, seed=0):
    """Jittered fluid block in a walled tank, random velocities and densities, variable h."""
    rng = np.random.default_rng(seed)
    dx = 1.0 / n_side
    xf = lattice([0, 0], [1, 1], dx) + rng.uniform(-0.15, 0.15, (n_side**2, 2)) * dx
    xw = []
    for xx in lattice([-3 * dx, -3 * dx], [1 + 3 * dx, 1.0], dx):
        if not (0 < xx[0] < 1 and xx[1] > 0):
            xw.append(xx)
    xw = np.array(xw)
    x = np.concatenate([xf, xw])
    nf, nw = len(xf), len(xw)
    kind = np.concatenate([np.full(nf, FLUID), np.full(nw, WALL)])
    spacing = dx * rng.uniform(0.95, 1.05, nf + nw)
    v = np.zeros_like(x)
    v[:nf] = rng.normal(size=(nf, 2)) * 0.5
    v[nf:] = rng.normal(size=(nw, 2)) * 0.05  # moving walls exercise the ghost velocity 2 v_w - vtilde
    rho = np.concatenate([1000 * (1 + 0.01 * rng.normal(size=nf)), np.full(nw, 1000.0)])
    m = 1000 * spacing**2 * rng.uniform(0.9, 1.1, nf + nw)
    return x, v, rho, m, spacing, kind, nf, nw


@pytest.mark.parametrize("delta", [0.0, 0.1])
def test_rhs_matches_numpy_loops(delta):
    x, v, rho, m, spacing, kind, nf, nw = _tank()
    prm = {
        "rho0": 1000.0,
        "c0": 20.0,
        "gamma": 7.0,
        "pb": 0.0,
        "alpha": 0.1,
        "beta": 0.2,
        "mu": 1.5,
        "g": np.array([0.3, -9.81]),
        "delta": delta,
    }
    h_ratio = 1.23
    h = h_ratio * spacing
    dt = 1e-3
    box = Box([-1, -1], [2, 2])
    kernel = CubicSpline()
    scheme = wcsph(box, nf, nw, kernel=kernel, laminar_viscosity=True, density_diffusion=delta > 0)
    params = Params.create(
        dim=2,
        h_ratio=h_ratio,
        alpha=prm["alpha"],
        beta=prm["beta"],
        c0=prm["c0"],
        rho0=prm["rho0"],
        gamma=prm["gamma"],
        viscosity=prm["mu"],
        gravity=prm["g"],
        delta=delta,
        dtype=jnp.float64,
    )
    p = Particles.create(
        x, spacing=spacing, density=rho, mass=m, velocity=v, h_ratio=h_ratio, kind=kind, dtype=jnp.float64
    )
    nbrs = AllPairs(box, kappa=2.0).allocate(p.position, p.h)
    p2, acc, _, _ = evaluate(scheme, p, nbrs, params, p.velocity, jnp.float64(dt))
    rho_ref, p_ref, acc_ref = reference_rhs(x, v, rho, m, h, kind, prm, dt)
    np.testing.assert_allclose(np.asarray(p2.density), rho_ref, rtol=1e-12)
    np.testing.assert_allclose(np.asarray(p2.pressure), p_ref, rtol=1e-9, atol=1e-9 * np.abs(p_ref).max())
    scale = np.abs(acc_ref).max()
    np.testing.assert_allclose(np.asarray(acc)[:nf], acc_ref[:nf], rtol=1e-9, atol=1e-11 * scale)
    assert np.all(np.asarray(acc)[nf:] == 0.0), "walls do not accelerate"


def test_rhs_matches_numpy_loops_periodic_free_slip():
    """Periodic fluid (minimum image) with background pressure; no walls; dt = None leaves rho."""
    rng = np.random.default_rng(3)
    n_side = 9
    dx = 1.0 / n_side
    x = lattice([0, 0], [1, 1], dx) + rng.uniform(-0.2, 0.2, (n_side**2, 2)) * dx
    x = np.mod(x, 1.0)
    n = len(x)
    v = rng.normal(size=(n, 2))
    rho = 1.0 + 0.02 * rng.normal(size=n)
    spacing = dx * rng.uniform(0.97, 1.03, n)
    m = spacing**2 * rho
    kind = np.full(n, FLUID)
    prm = {
        "rho0": 1.0,
        "c0": 10.0,
        "gamma": 7.0,
        "pb": 1.0,
        "alpha": 0.05,
        "beta": 0.0,
        "mu": 0.01,
        "g": np.zeros(2),
        "delta": 0.0,
    }
    box = Box([0, 0], [1, 1], periodic=(True, True))
    scheme = wcsph(box, n, 0, laminar_viscosity=True)
    params = Params.create(
        dim=2,
        alpha=prm["alpha"],
        c0=prm["c0"],
        rho0=1.0,
        gamma=7.0,
        viscosity=prm["mu"],
        background_pressure=1.0,
        dtype=jnp.float64,
    )
    p = Particles.create(x, spacing=spacing, density=rho, mass=m, velocity=v, kind=kind, dtype=jnp.float64)
    nbrs = AllPairs(box, kappa=2.0).allocate(p.position, p.h)
    p2, acc, _, _ = evaluate(scheme, p, nbrs, params, p.velocity, None)
    _rho_ref, p_ref, acc_ref = reference_rhs(x, v, rho, m, 1.23 * spacing, kind, prm, 0.0, periodic_len=1.0)
    np.testing.assert_allclose(np.asarray(p2.density), rho, rtol=0)
    np.testing.assert_allclose(np.asarray(p2.pressure), p_ref, rtol=1e-12)
    np.testing.assert_allclose(np.asarray(acc), acc_ref, rtol=1e-9, atol=1e-11 * np.abs(acc_ref).max())
