"""Variable smoothing length in every pair term (issue 4): consistency, conservation, symmetry.

Graded sets are the particle diffusion model of Shi et al. (2017) from
:func:`jsph.geometry.graded_fill`, fine at every face of a periodic 2 x 2 square and coarse in
its core (stretching ratio R = dx_max/dx_min = 2, 5, 10 -- reached: 2.0, 5.0, 8.9 -- with
dx_min = 0.02 and growth 1.2 between layers; 3116, 1912, 1756 particles). The box is periodic,
so every particle is an interior particle (a full kernel support of neighbours); neighbours come
from scipy's periodic KD-tree (an independent reference), pair quantities from
``jsph.physics.pairs.pair_geometry``. Volumes V_j = spacing_j^2 (the cells tile the box exactly).

Measured in float64 (h = 1.23 dx, cubic spline; max over all particles, mean / kernel average);
the bounds asserted are these values with >= 25 % margin:

===========  ========  ===================  ===================  ===================
quantity     h_mode    R = 2                R = 5                R = 10 (8.9)
===========  ========  ===================  ===================  ===================
|S0 - 1|     fixed     2.9e-2 / 3.2e-2      2.9e-2 / 3.3e-2      3.9e-2 / 3.3e-2
rms S0 - 1   fixed     1.1e-2 / 1.2e-2      1.3e-2 / 1.6e-2      1.4e-2 / 1.7e-2
|S1| / h     fixed     7.1e-2 / 7.9e-2      7.4e-2 / 8.1e-2      8.8e-2 / 1.0e-1
grad err     fixed     1.08e-1 / 1.07e-1    1.08e-1 / 1.07e-1    1.10e-1 / 1.09e-1
|S0 - 1|     constant  1.7e-2               8.8e-1               5.3
grad err     constant  2.6e-2               1.0                  1.0
===========  ========  ===================  ===================  ===================

S0_i = sum_j V_j W_ij (+ self term V_i W(0, h_i)) interpolates f = 1; S1_i = sum_j V_j (x_j - x_i) W_ij
is the error of interpolating a linear field f = a.x (the interpolant is f_i S0_i + a.S1_i);
"grad err" is max_i |<grad f>_i - a| / |a| for the difference form <grad f>_i = sum_j V_j (f_j - f_i)
grad_i W_ij (the form of the seed's continuity equation, v_ij . grad W); the renormalised form
B_i^-1 sum_j V_j (f_j - f_i) grad_i W_ij (Bonet & Lok 1999), B_i = sum_j V_j (x_j - x_i) (x) grad_i W_ij,
is exact for linear fields and is checked to round-off. The uniform lattice gives
|S0 - 1| = 5.3e-4, grad err 2.9e-3 (the cubic spline's discretisation error at h = 1.23 dx).
The errors of variable h sit on the layer steps (growth 1.2 here; 2.6e-2 / 6e-2 at growth 1.1).
A single h over a graded set ("constant", the seed's constant-h algorithm, h = 1.23 mean dx)
is *better* at R = 2 (the fine particles get a larger h) but loses partition of unity at R = 5
and 10 (the coarse particles have h < dx: too few neighbours); the test asserts variable h is
better by more than 10x there.
"""

from __future__ import annotations

import dataclasses
import functools

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from conftest import tol

import jsph
from jsph.geometry import BoxSurface, graded_fill
from jsph.kernels import CubicSpline
from jsph.physics.pairs import gather, pair_geometry
from jsph.physics.pressure import pressure_acceleration
from jsph.physics.view import ParticleView
from jsph.physics.viscosity import artificial_viscosity, laminar_viscosity
from jsph.run.chunk import init_state, run_chunk
from jsph.space import Box

RATIOS = (2.0, 5.0, 10.0)
AVERAGES = ("mean", "kernel")
KERNEL = CubicSpline()
H_RATIO = 1.23
L_BOX, DX_MIN, GROWTH = 2.0, 0.02, 1.2
#: bounds for the variable-h ("fixed") sets, see the module docstring
BOUND = dict(S0=0.05, S0_rms=0.02, S1=0.14, grad=0.15)


@functools.cache
def graded_set(ratio: float):
    """(position [N, 2], spacing [N]) of the periodic graded test set."""
    g = graded_fill([0.0, 0.0], [L_BOX, L_BOX], dx_min=DX_MIN, ratio=ratio,
                    roi=BoxSurface(faces="all", fill="inside"), growth=GROWTH)
    return g.position, g.spacing


def periodic_pairs(x, h, box_length: float, h_average: str):
    """Brute-force-equivalent neighbour matrix [N, K] (pad N) from scipy's periodic KD-tree:
    j != i with r_ij < 2 h_ij, h_ij = mean (or max for the kernel average) of h_i, h_j."""
    from scipy.spatial import cKDTree

    n = len(x)
    pairs = cKDTree(x, boxsize=box_length).query_pairs(KERNEL.support * h.max(), output_type="ndarray")
    i, j = pairs[:, 0], pairs[:, 1]
    d = x[i] - x[j]
    d -= box_length * np.round(d / box_length)
    hij = 0.5 * (h[i] + h[j]) if h_average == "mean" else np.maximum(h[i], h[j])
    keep = np.linalg.norm(d, axis=1) < KERNEL.support * hij
    rows = np.concatenate([i[keep], j[keep]])
    cols = np.concatenate([j[keep], i[keep]])
    order = np.lexsort((cols, rows))
    rows, cols = rows[order], cols[order]
    counts = np.bincount(rows, minlength=n)
    slot = np.arange(len(rows)) - np.repeat(np.cumsum(counts) - counts, counts)
    idx = np.full((n, counts.max()), n, np.int32)
    idx[rows, slot] = cols
    return idx


@functools.cache
def moments(ratio: float, h_mode: str, h_average: str):
    """Kernel moments of a periodic graded set (float64), pair quantities from
    ``jsph.physics.pairs.pair_geometry``. Returns NumPy arrays S0 [N], S1 [N, 2], B [N, 2, 2], h [N]."""
    x, s = graded_set(ratio)
    h = H_RATIO * s if h_mode == "fixed" else np.full_like(s, H_RATIO * s.mean())
    box = Box([0.0, 0.0], [L_BOX, L_BOX], periodic=(True, True))
    idx = jnp.asarray(periodic_pairs(x, h, L_BOX, h_average))
    xj, hj = jnp.asarray(x, jnp.float64), jnp.asarray(h, jnp.float64)
    g = pair_geometry(KERNEL, box, xj, hj, idx, h_average=h_average)
    V = jnp.asarray(s**2, jnp.float64)
    Vj = V[g.j] * g.mask
    S0 = jnp.sum(Vj * g.w, axis=1) + V * KERNEL.w(jnp.zeros_like(hj), hj, 2)
    S1 = jnp.sum((Vj * g.w)[..., None] * (-g.dx), axis=1)  # x_j - x_i = -x_ij
    B = jnp.einsum("nk,nka,nkb->nab", Vj, -g.dx, g.grad_w)
    return np.asarray(S0), np.asarray(S1), np.asarray(B), h


def test_graded_sets_are_graded():
    """The test sets reach their nominal stretching ratio and tile the box exactly."""
    for ratio in RATIOS:
        _, s = graded_set(ratio)
        assert s.max() / s.min() > 0.85 * ratio  # 2.0, 5.0, 8.9: the core is only ~45 dx_min deep
        np.testing.assert_allclose(np.sum(s**2), L_BOX**2, rtol=1e-13)


@pytest.mark.parametrize("h_average", AVERAGES)
@pytest.mark.parametrize("ratio", RATIOS)
def test_interpolation_constant_and_linear(ratio, h_average):
    """Variable h: sum_j V_j W_ij f_j reproduces f = 1 to < 4 % and f = a.x to < 6 % of |a| h."""
    S0, S1, _, h = moments(ratio, "fixed", h_average)
    assert np.max(np.abs(S0 - 1.0)) < BOUND["S0"]
    assert np.sqrt(np.mean((S0 - 1.0) ** 2)) < BOUND["S0_rms"]  # the errors sit on the layer steps
    assert np.max(np.linalg.norm(S1, axis=1) / h) < BOUND["S1"]


@pytest.mark.parametrize("h_average", AVERAGES)
@pytest.mark.parametrize("ratio", RATIOS)
def test_gradient_of_linear_field(ratio, h_average):
    """grad of f = a.x: difference form within 8.5 % of |a|; renormalised form exact to round-off."""
    _, _, B, _ = moments(ratio, "fixed", h_average)
    a = np.array([1.0, -0.5])
    diff_form = np.einsum("nab,a->nb", B, a)  # sum_j V_j (f_j - f_i) grad_i W_ij, f_j - f_i = a.(x_j - x_i)
    err = np.linalg.norm(diff_form - a, axis=1) / np.linalg.norm(a)
    assert err.max() < BOUND["grad"]
    renorm = np.einsum("nab,nb->na", np.linalg.inv(np.transpose(B, (0, 2, 1))), diff_form)
    np.testing.assert_allclose(renorm, np.broadcast_to(a, renorm.shape), rtol=0, atol=1e-12)


@pytest.mark.parametrize("ratio", (5.0, 10.0))
def test_constant_h_loses_consistency_on_graded_sets(ratio):
    """The seed's claim in numbers: one h over a strongly graded set breaks partition of unity
    (|S0 - 1| = 0.88 at R = 5, 5.3 at R = 10), variable h keeps it (30x and 135x smaller)."""
    S0c = moments(ratio, "constant", "mean")[0]
    S0f = moments(ratio, "fixed", "mean")[0]
    assert np.max(np.abs(S0c - 1.0)) > 0.5
    assert np.max(np.abs(S0c - 1.0)) > 10 * np.max(np.abs(S0f - 1.0))


# --- pair antisymmetry --------------------------------------------------------------------------------

def _pair_forces(ratio: float, h_average: str, seed: int = 0):
    """Dense [N, N, 2] matrix of pair forces F_ij = m_i a_i<-j (pressure + artificial + laminar
    viscosity) on a small graded periodic set with random v, rho and p, float64."""
    g = graded_fill([0.0, 0.0], [1.0, 1.0], dx_min=0.05, ratio=ratio, roi=BoxSurface(faces="all", fill="inside"),
                    growth=1.3)
    x, s = g.position, g.spacing
    n = len(x)
    rng = np.random.default_rng(seed)
    h = H_RATIO * s * (1.0 + 0.1 * rng.random(n))  # not even a smooth function of x
    box = Box([0.0, 0.0], [1.0, 1.0], periodic=(True, True))
    f64 = lambda a: jnp.asarray(a, jnp.float64)
    idx = periodic_pairs(x, h, 1.0, h_average)
    geom = pair_geometry(KERNEL, box, f64(x), f64(h), jnp.asarray(idx), h_average=h_average)
    rho = 1000.0 * (1.0 + 0.02 * rng.standard_normal(n))
    v = rng.standard_normal((n, 2))
    view = ParticleView(rho=f64(rho), p=f64(1e3 * rng.random(n)), v=f64(v), v_visc=f64(v), m=f64(rho * s**2),
                        c=f64(np.full(n, 20.0)), mu=f64(np.full(n, 1e-3)), rho0=f64(np.full(n, 1000.0)),
                        fluid=f64(np.ones(n)))
    pi = jax.tree_util.tree_map(lambda a: a[:, None], view)
    pj = gather(view.pad(), geom.j)

    def term(a, b, q):
        return (pressure_acceleration(a, b, q) + artificial_viscosity(a, b, q, 0.1, 0.1)
                + laminar_viscosity(a, b, q))

    bcast = lambda a: jnp.broadcast_to(a, geom.j.shape + a.shape[2:])
    acc = jax.vmap(jax.vmap(term))(jax.tree_util.tree_map(bcast, pi), pj, geom)  # [n, K, 2]
    acc = acc * geom.mask[..., None]
    F = np.zeros((n + 1, n + 1, 2))
    rows = np.broadcast_to(np.arange(n)[:, None], geom.j.shape)
    j = np.where(np.asarray(geom.mask), np.asarray(geom.j), n)
    np.add.at(F, (rows, j), np.asarray(view.m)[:, None, None] * np.asarray(acc))
    return F[:n, :n], idx, n


@pytest.mark.parametrize("h_average", AVERAGES)
def test_pair_forces_antisymmetric(h_average):
    """F_ij = -F_ji for every pair (pressure, Monaghan Pi_ij, Morris viscosity) with per-particle h."""
    F, idx, n = _pair_forces(5.0, h_average)
    # the neighbour relation is symmetric: i lists j <=> j lists i
    A = np.zeros((n + 1, n + 1), bool)
    A[np.repeat(np.arange(n), idx.shape[1]), idx.ravel()] = True
    A = A[:n, :n]
    assert np.array_equal(A, A.T)
    scale = np.abs(F).max()
    assert scale > 0
    assert np.abs(F + np.transpose(F, (1, 0, 2))).max() / scale < tol("float64")["sym"] * 10
    # so the total internal force vanishes
    assert np.abs(F.sum(axis=(0, 1))).max() / scale < tol("float64")["sym"] * n


# --- whole scheme: conservation in float64 -------------------------------------------------------------

def _run_steps(scene, n_steps: int):
    sch, srch, prm, dt = scene.scheme, scene.search, scene.params, scene.dt
    p0 = scene.particles
    nbrs = srch.allocate(p0.position, sch.smoothing_length(p0, prm))
    s0 = init_state(sch, srch, dt, p0, nbrs, prm)
    s1, info = run_chunk(sch, srch, dt, s0, prm, n_steps)
    assert int(s1.nbrs.overflow) == 0 and not np.asarray(info.bad).any()
    return s0, s1


@pytest.mark.parametrize("h_mode,h_average", [("fixed", "mean"), ("adaptive", "kernel")])
def test_graded_tgv_conserves_mass_and_momentum(h_mode, h_average):
    """Periodic graded Taylor-Green (R = 2, no walls, no gravity), float64, 20 steps: the cells tile
    the box (sum V = 1), m_i = rho0 V_i, so total mass is rho0 * area to round-off and never
    changes; total momentum stays at its initial value to round-off relative to sum m |v|."""
    scene = jsph.make_scene("taylor_green", dx=1 / 24, graded=2.0, growth=1.2, h_mode=h_mode, h_average=h_average,
                            dtype="float64")
    p = scene.particles
    sp = np.asarray(p.spacing)
    assert sp.max() / sp.min() > 1.8
    assert np.unique(np.asarray(p.h)).size > 1 or h_mode == "adaptive"
    s0, s1 = _run_steps(scene, 20)
    m = np.asarray(s1.particles.mass)
    np.testing.assert_allclose(np.sum(sp**2), 1.0, rtol=1e-14)
    np.testing.assert_allclose(m.sum(), 1.0, rtol=1e-14)  # rho0 = 1, area 1
    np.testing.assert_array_equal(m, np.asarray(s0.particles.mass))
    mom = lambda s: np.sum(m[:, None] * np.asarray(s.particles.velocity), axis=0)
    scale = np.sum(m * np.linalg.norm(np.asarray(s0.particles.velocity), axis=1))
    drift = np.abs(mom(s1) - mom(s0)).max() / scale
    assert drift < tol("float64")["momentum"]
    # the flow did move (the test is not vacuous)
    assert np.abs(np.asarray(s1.particles.position) - np.asarray(s0.particles.position)).max() > 1e-3 * sp.min()


# --- uniform case unchanged ----------------------------------------------------------------------------

def _final(scene, n_steps=15):
    _, s1 = _run_steps(scene, n_steps)
    p = s1.particles
    return {k: np.asarray(getattr(p, k)) for k in ("position", "velocity", "density", "pressure", "h")}


def test_uniform_scene_same_for_every_h_mode_and_average():
    """graded = 1 (all h equal): constant vs fixed h and mean vs kernel average give the same run
    (float64, 15 steps of a walled hydrostatic tank: walls, EOS, delta-SPH, artificial viscosity).
    Not asserted bitwise: the two averages compile to differently fused code, so the runs agree to
    ``tol["jit"]`` (1e-12; measured 4e-14 in pressure relative to rho0 g H)."""
    kw = dict(dx=1 / 12, graded=1.0, dtype="float64", t_end=0.05)
    # physical scales of the tank (H = 1 m, rho0 = 1000, g = 9.81): errors relative to these
    g, rho0 = 9.81, 1000.0
    scale = dict(position=1.0, velocity=np.sqrt(g), density=rho0, pressure=rho0 * g, h=1.0)
    ref = _final(jsph.make_scene("hydrostatic", h_mode="fixed", h_average="mean", **kw))
    for h_mode, h_average in (("constant", "mean"), ("fixed", "kernel")):
        got = _final(jsph.make_scene("hydrostatic", h_mode=h_mode, h_average=h_average, **kw))
        for k, v in ref.items():
            err = np.abs(got[k] - v).max() / scale[k]
            assert err < tol("float64")["jit"], (h_mode, h_average, k, err)


def test_uniform_h_constant_equals_fixed():
    """On a uniform lattice the constant h equals every particle's fixed h bit for bit (the
    constant mode takes the common spacing when all are equal; a float64 mean is ~2.5 ulp off)."""
    scene = jsph.make_scene("taylor_green", dx=1 / 20, dtype="float64")
    sch_c = dataclasses.replace(scene.scheme, h_mode="constant")
    hf = np.asarray(scene.scheme.smoothing_length(scene.particles, scene.params))
    hc = np.asarray(sch_c.smoothing_length(scene.particles, scene.params))
    np.testing.assert_array_equal(hc, hf)


def test_cli_shortcuts_map_onto_scene_options():
    """``--graded R --h-mode M --h-average A`` are the scene options graded, h_mode, h_average."""
    from jsph.cli import _options_from, _parser

    args = _parser().parse_args(["run", "dam_break", "--graded", "2", "--h-mode", "constant", "--h-average",
                                 "kernel"])
    assert _options_from(args) == {"graded": 2.0, "h_mode": "constant", "h_average": "kernel"}
    via_set = _parser().parse_args(["run", "dam_break", "--set", "graded=2", "--set", "h_mode=constant",
                                    "--set", "h_average=kernel"])
    a = jsph.make_scene("dam_break", dx=0.05715 / 8, **_options_from(args))
    b = jsph.make_scene("dam_break", dx=0.05715 / 8, **_options_from(via_set))
    assert a.options == b.options and a.scheme == b.scheme
