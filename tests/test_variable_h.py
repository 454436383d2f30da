"""Variable smoothing length in every pair term (issue 4): consistency, conservation, symmetry.

Graded sets are the particle diffusion model of Shi et al. (2017) from
:func:`jsph.geometry.graded_fill`, fine at every face of a periodic 2 x 2 square and coarse in
its core (stretching ratio R = dx_max/dx_min = 2, 5, 10 -- reached: 2.0, 5.0, 8.9 -- with
dx_min = 0.02 and growth 1.2 between layers; 3116, 1912, 1756 particles). The box is periodic,
so every particle is an interior particle (a full kernel support of neighbours); neighbours come
from scipy's periodic KD-tree (an independent reference), pair quantities from
``jsph.physics.pairs.pair_geometry``. Volumes V_j = spacing_j^2 (the cells tile the box exactly).

Measured in float64 (h = 1.23 dx, cubic spline; max over all particles, mean / kernel average):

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

The bounds asserted are NOT these figures plus a margin; they come from the grading itself. Across
one layer step the spacing changes by the growth factor g, so a particle's neighbours have h up to
g times its own; with the mean h_ij a kernel W(r, h_ij) ~ h_ij^-d differs in normalisation from
W(r, h_i) by at most d (g - 1) / 2 (first order in g - 1), and so does any moment built from it.
That gives the first-order bound eps_g = d (g - 1) / 2 = 0.2 (2D, g = 1.2) for |S0 - 1|, |S1| / h
and the gradient error; the rms of S0 - 1 must be below eps_g / 4, because the error lives on the
layer steps only (one particle row in ~1/(g - 1) = 5 between steps, and the rms over the set is at
most 1/2 the maximum). Constant h breaks the bound at R = 5 and 10 (0.88, 5.3).
S0_i = sum_j V_j W_ij (+ self term V_i W(0, h_i)) interpolates f = 1; S1_i = sum_j V_j (x_j - x_i) W_ij
is the error of interpolating a linear field f = a.x (the interpolant is f_i S0_i + a.S1_i);
"grad err" is max_i |<grad f>_i - a| / |a| for the difference form <grad f>_i = sum_j V_j (f_j - f_i)
grad_i W_ij. The code applies that form in its continuity equation (d rho_i/dt = sum_j m_j rho_i/rho_j
v_ij . grad_i W_ij): ``test_continuity_term_on_a_linear_velocity_field`` checks the code's term against
the moment B_i = sum_j (m_j/rho_j) (x_j - x_i) (x) grad_i W_ij (d rho_i/dt = -rho_i tr(A B_i) for
v = A x) computed here from the pair geometry, to round-off. (The previous "renormalised form exact"
check applied inv(B^T) to B^T a: true for any invertible B; jsph has no renormalised operator.)
The uniform lattice gives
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

import equinox as eqx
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
from jsph.space import Box

RATIOS = (2.0, 5.0, 10.0)
AVERAGES = ("mean", "kernel")
KERNEL = CubicSpline()
H_RATIO = 1.23
L_BOX, DX_MIN, GROWTH = 2.0, 0.02, 1.2
#: first-order bound of the grading (module docstring): d (g - 1) / 2 in 2D with growth g
EPS_G = 2 * (GROWTH - 1.0) / 2
BOUND = {"S0": EPS_G, "S0_rms": EPS_G / 4, "S1": EPS_G, "grad": EPS_G}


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
    """Variable h: sum_j V_j W_ij f_j reproduces f = 1 and f = a.x within the grading's first-order
    bound d (g - 1) / 2 = 0.2 (of 1 and of |a| h), the rms of S0 - 1 within 0.05."""
    S0, S1, _, h = moments(ratio, "fixed", h_average)
    assert np.max(np.abs(S0 - 1.0)) < BOUND["S0"]
    assert np.sqrt(np.mean((S0 - 1.0) ** 2)) < BOUND["S0_rms"]  # the errors sit on the layer steps
    assert np.max(np.linalg.norm(S1, axis=1) / h) < BOUND["S1"]


@pytest.mark.parametrize("h_average", AVERAGES)
@pytest.mark.parametrize("ratio", RATIOS)
def test_gradient_of_linear_field(ratio, h_average):
    """grad of f = a.x: the difference form is within the grading bound d (g - 1) / 2 = 0.2 of |a|."""
    _, _, B, _ = moments(ratio, "fixed", h_average)
    a = np.array([1.0, -0.5])
    diff_form = np.einsum("nab,a->nb", B, a)  # sum_j V_j (f_j - f_i) grad_i W_ij, f_j - f_i = a.(x_j - x_i)
    err = np.linalg.norm(diff_form - a, axis=1) / np.linalg.norm(a)
    assert err.max() < BOUND["grad"]


@pytest.mark.parametrize("h_average", AVERAGES)
def test_continuity_term_on_a_linear_velocity_field(h_average):
    """The code's continuity pair term (``jsph.physics.continuity.continuity``), summed over the
    scipy neighbours of a graded periodic set with random densities and masses m_j = rho0 V_j:
    d rho_i/dt = -rho_i tr(A B_i) for v = A x, B_i = sum_j (m_j/rho_j) (x_j - x_i) (x) grad_i W_ij.
    Same products summed in another order: float64 round-off, 1e-12 of max |d rho/dt|."""
    from jsph.physics.continuity import continuity

    x, s = graded_set(5.0)
    n = len(x)
    rng = np.random.default_rng(3)
    h = H_RATIO * s
    box = Box([0.0, 0.0], [L_BOX, L_BOX], periodic=(True, True))
    f64 = lambda a: jnp.asarray(a, jnp.float64)
    idx = periodic_pairs(x, h, L_BOX, h_average)
    g = pair_geometry(KERNEL, box, f64(x), f64(h), jnp.asarray(idx), h_average=h_average)
    rho = 1000.0 * (1.0 + 0.05 * rng.standard_normal(n))
    m = 1000.0 * s**2
    A = np.array([[0.3, -1.1], [0.7, 0.2]])
    # minimum-image velocity of a linear field: v_j - v_i = A (x_j - x_i) with the periodic x_j - x_i
    v = np.zeros((n, 2))
    view = _view(rho, v, m, n)
    pi = jax.tree_util.tree_map(lambda a: a[:, None], view)
    pj = gather(view.pad(), g.j)
    dv = np.einsum("ab,nkb->nka", A, -np.asarray(g.dx))  # v_j - v_i per pair
    pj = dataclasses.replace(pj, v=jnp.asarray(dv))  # pi.v = 0, so v_ij = -dv
    bcast = lambda a: jnp.broadcast_to(a, g.j.shape + a.shape[2:])
    per_pair = jax.vmap(jax.vmap(continuity))(jax.tree_util.tree_map(bcast, pi), pj, g) * g.mask
    drho = np.asarray(jnp.sum(per_pair, axis=1))
    vol = (m / rho)[np.asarray(g.j)] * np.asarray(g.mask)
    B = np.einsum("nk,nka,nkb->nab", vol, -np.asarray(g.dx), np.asarray(g.grad_w))
    expected = -rho * np.einsum("ab,nba->n", A, B)
    assert np.abs(drho - expected).max() < 1e-12 * np.abs(expected).max()
    # and it approximates -rho div v = -rho tr(A) within the grading bound
    assert np.abs(drho / (-rho * np.trace(A)) - 1).max() < 4 * EPS_G  # |A| / |tr A| = 2.5: 4 eps_g covers it


def _view(rho, v, m, n):
    f64 = lambda a: jnp.asarray(a, jnp.float64)
    return ParticleView(rho=f64(rho), p=f64(np.zeros(n)), v=f64(v), v_visc=f64(v), m=f64(m),
                        c=f64(np.full(n, 20.0)), mu=f64(np.full(n, 1e-3)), rho0=f64(np.full(n, 1000.0)),
                        fluid=f64(np.ones(n)), material=jnp.zeros(n, jnp.int32), h=f64(np.ones(n)),
                        w_dx=f64(np.ones(n)))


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
    view = dataclasses.replace(_view(rho, v, rho * s**2, n), p=f64(1e3 * rng.random(n)))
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

def _run_steps(scene, n_steps: int, particles=None):
    """(initial Particles, final Frame) of ``n_steps`` through the public ``jsph.rollout``."""
    out = jsph.rollout(scene, n_steps=n_steps, particles=particles)  # raises RolloutError on overflow / blow-up
    return (scene.particles if particles is None else particles), out.final


@pytest.mark.parametrize("h_mode,h_average", [("fixed", "mean"), ("adaptive", "kernel")])
def test_graded_tgv_conserves_momentum(h_mode, h_average):
    """Periodic graded Taylor-Green (R = 2, no walls, no gravity), float64, 20 steps: total momentum
    stays at its initial value to round-off relative to sum m |v| (the pair forces are antisymmetric
    with per-particle h, ``test_pair_forces_antisymmetric``; no wall or body force acts). Mass is not
    asserted: no code path of a run writes it (it is checked where something could change it: the
    output round trip and resume, tests/test_conservation.py)."""
    # the plain shift and the symmetric pressure form (every momentum term a pair force; neither the consistent
    # shift's ALE correction nor the difference-form pressure gradient is one)
    scene = jsph.make_scene("taylor_green", dx=1 / 24, graded=2.0, growth=1.2, h_mode=h_mode, h_average=h_average,
                            dtype="float64", ale=False, pressure="symmetric")
    p = scene.particles
    sp = np.asarray(p.spacing)
    assert sp.max() / sp.min() > 1.8
    assert np.unique(np.asarray(p.h)).size > 1 or h_mode == "adaptive"
    # random velocity noise breaks the Taylor-Green symmetry, under which even asymmetric pair forces
    # would sum to zero (an unperturbed TGV passes with a pressure term that is not antisymmetric)
    noise = 0.2 * np.random.default_rng(5).standard_normal(np.shape(p.velocity))
    p = eqx.tree_at(lambda q: q.velocity, p, jnp.asarray(np.asarray(p.velocity) + noise, p.velocity.dtype))
    p0, f1 = _run_steps(scene, 20, particles=p)
    m = np.asarray(p0.mass)
    mom = lambda v: np.sum(m[:, None] * np.asarray(v), axis=0)
    scale = np.sum(m * np.linalg.norm(np.asarray(p0.velocity), axis=1))
    drift = np.abs(mom(f1.velocity) - mom(p0.velocity)).max() / scale
    assert drift < tol("float64")["momentum"]
    # the flow did move (the test is not vacuous)
    assert np.abs(np.asarray(f1.position) - np.asarray(p0.position)).max() > 1e-3 * sp.min()


# --- uniform case unchanged ----------------------------------------------------------------------------

def _final(scene, n_steps=15):
    _, f = _run_steps(scene, n_steps)
    return {k: np.asarray(getattr(f, k)) for k in ("position", "velocity", "density", "pressure", "h")}


def test_uniform_scene_same_for_every_h_mode_and_average():
    """graded = 1 (all h equal): constant vs fixed h and mean vs kernel average give the same run
    (float64, 15 steps of a walled hydrostatic tank: walls, EOS, delta-SPH, artificial viscosity).
    Not asserted bitwise: the two averages compile to differently fused code, so the runs agree to
    ``tol["jit"]`` (1e-12; measured 4e-14 in pressure relative to rho0 g H)."""
    kw = {"dx": 1 / 12, "graded": 1.0, "dtype": "float64", "t_end": 0.05, "quiet_start": False}
    # physical scales of the tank (H = 1 m, rho0 = 1000, g = 9.81): errors relative to these
    g, rho0 = 9.81, 1000.0
    scale = {"position": 1.0, "velocity": np.sqrt(g), "density": rho0, "pressure": rho0 * g, "h": 1.0}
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
