"""Terms and stages, the block layout, wall motions and the time-step control (the architecture).

References are NumPy loops over all pairs (for the stage chain and the neighbour masks), the wall-BC
identity a_w <-> g - a_w (Adami et al. 2012, eq. 28: only g - a_w enters) and the analytic kinematics of
a prescribed motion; tolerances are float64 round-off of the sums (1e-12 relative)."""

from __future__ import annotations

import re
from typing import ClassVar

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest

import jsph
from jsph import FLUID, WALL, BODY, Block, Layout, PairStage, Scheme
from jsph.geometry import lattice
from jsph.integrator import AdaptiveStep, FixedStep, PrescribedMotion, kick_drift_kick
from jsph.neighbors import AllPairs
from jsph.physics import AbstractTerm
from jsph.run.core import run_steps


def test_layout_blocks_and_bad_layouts():
    lay = Layout.from_blocks([("water", FLUID, 5), ("air", FLUID, 3), ("tank", WALL, 4), ("wedge", BODY, 2)])
    assert (lay.n, lay.n_fluid, lay.n_wall, lay.n_body) == (14, 8, 4, 2)
    assert lay.fluid == slice(0, 8) and lay.walls == slice(8, 12) and lay.bodies == slice(12, 14)
    assert lay.boundary == slice(8, 14) and lay.rows("air") == slice(5, 8)
    assert lay.kinds().tolist() == [FLUID] * 8 + [WALL] * 4 + [BODY] * 2
    with pytest.raises(ValueError, match="layout: block 'f' .*rows must be ordered fluid, walls, bodies"):
        Layout((Block("w", WALL, 0, 3), Block("f", FLUID, 3, 5)))
    with pytest.raises(ValueError, match="layout: block 'b' rows"):
        Layout((Block("a", FLUID, 0, 3), Block("b", WALL, 4, 5)))
    with pytest.raises(ValueError, match="block: no block named 'nope'"):
        lay.block("nope")


class ShepardSum(AbstractTerm):
    """S_i = sum_j V_j W_ij (an auxiliary field)."""

    produces: ClassVar[str] = "shepard"
    neighbours: ClassVar[str] = "all"

    def pair(self, pi, pj, g, params):
        return pj.m / pj.rho * g.w


class ShepardGradient(AbstractTerm):
    """sum_j V_j (S_j - S_i) grad_i W_ij: reads the field of the earlier stage (into the shift slot)."""

    produces: ClassVar[str] = "shift"
    neighbours: ClassVar[str] = "all"

    def pair(self, pi, pj, g, params):
        return pj.m / pj.rho * (pj.aux["shepard"] - pi.aux["shepard"]) * g.grad_w


class SameMaterialMass(AbstractTerm):
    produces: ClassVar[str] = "energy_rate"
    neighbours: ClassVar[str] = "same_material"

    def pair(self, pi, pj, g, params):
        return pj.m * g.w


class OtherMaterialMass(AbstractTerm):
    produces: ClassVar[str] = "density_rate"
    neighbours: ClassVar[str] = "other_material"

    def pair(self, pi, pj, g, params):
        return pj.m * g.w


def _blob(n_side=8, seed=0):
    rng = np.random.default_rng(seed)
    dx = 1.0 / n_side
    x = lattice([0, 0], [1, 1], dx) + rng.uniform(-0.2, 0.2, (n_side**2, 2)) * dx
    n = len(x)
    sp = dx * rng.uniform(0.9, 1.1, n)
    rho = 1.0 + 0.05 * rng.normal(size=n)
    mat = (x[:, 0] > 0.5).astype(np.int32)
    p = jsph.Particles.create(x, spacing=sp, density=rho, mass=rho * sp**2, material=mat, dtype=jnp.float64)
    box = jsph.Box([-1, -1], [2, 2])
    params = jsph.Params.create(dim=2, rho0=[1.0, 1.0], c0=[10.0, 10.0], gamma=[7.0, 7.0], viscosity=[0.0, 0.0],
                                background_pressure=[0.0, 0.0], dtype=jnp.float64)
    return p, box, params


def _kernel_matrix(p):
    """Dense W_ij, grad_i W_ij (cubic spline, h_ij = (h_i + h_j)/2), j != i, as NumPy."""
    x, h = np.asarray(p.position), np.asarray(p.h)
    k = jsph.CubicSpline()
    dx = x[:, None, :] - x[None, :, :]
    r = np.linalg.norm(dx, axis=-1)
    hij = 0.5 * (h[:, None] + h[None, :])
    w = np.array(k.w(jnp.asarray(r), jnp.asarray(hij), 2))
    dw = np.asarray(k.dw_dr(jnp.asarray(r), jnp.asarray(hij), 2))
    with np.errstate(invalid="ignore", divide="ignore"):
        gw = np.where(r[..., None] > 0, dw[..., None] * dx / r[..., None], 0.0)
    np.fill_diagonal(w, 0.0)
    return w, gw


def test_a_stage_reads_the_field_of_an_earlier_stage():
    p, box, params = _blob()
    scheme = Scheme(box=box, layout=Layout.from_counts(p.n), stages=(
        PairStage("shepard", (ShepardSum(),)), PairStage("gradient", (ShepardGradient(),))))
    nbrs = AllPairs(box, kappa=2.0).allocate(p.position, p.h)
    _, d = jax.jit(scheme.rhs)(p, nbrs, params, p.velocity)
    w, gw = _kernel_matrix(p)
    vol = np.asarray(p.mass) / np.asarray(p.density)
    s = w @ vol
    ref = np.einsum("j,ij,ijd->id", vol, s[None, :] - s[:, None], gw)
    np.testing.assert_allclose(np.asarray(d.shift), ref, rtol=1e-12, atol=1e-12 * np.abs(ref).max())
    assert np.abs(ref).max() > 1e-3, "not a vacuous comparison"
    assert "shepard[fluid]: ShepardSum" in scheme.describe()[0]


def test_neighbour_masks_by_material():
    p, box, params = _blob(seed=1)
    scheme = Scheme(box=box, layout=Layout.from_counts(p.n),
                    stages=(PairStage("masks", (SameMaterialMass(), OtherMaterialMass())),))
    nbrs = AllPairs(box, kappa=2.0).allocate(p.position, p.h)
    _, d = jax.jit(scheme.rhs)(p, nbrs, params, p.velocity)
    w, _ = _kernel_matrix(p)
    m, mat = np.asarray(p.mass), np.asarray(p.material)
    same = mat[:, None] == mat[None, :]
    np.testing.assert_allclose(np.asarray(d.energy_rate), (w * same) @ m, rtol=1e-12)
    np.testing.assert_allclose(np.asarray(d.density_rate), (w * ~same) @ m, rtol=1e-12)
    assert np.asarray(d.density_rate).max() > 0 and np.asarray(d.energy_rate).max() > 0


def test_bad_stage_definitions_are_one_line_errors():
    with pytest.raises(ValueError, match="stage 'x': ShepardGradient produces shift, which is defined on fluid rows"):
        PairStage("x", (ShepardGradient(),), rows="boundary")
    with pytest.raises(ValueError, match="stage 'x': terms must be AbstractTerm"):
        PairStage("x", ("continuity",))
    with pytest.raises(ValueError, match=re.escape("h_mode: must be one of constant | fixed | adaptive, got 'x'")):
        Scheme(box=jsph.Box([0, 0], [1, 1]), layout=Layout.from_counts(1), stages=(), h_mode="x")


def _accelerated(a_wall):
    """The hydrostatic tank with its walls accelerating at ``a_wall`` (d = a t^2 / 2, u = a t)."""
    scene = jsph.make_scene("hydrostatic", dx=0.1, dtype="float64", time_step="fixed", quiet_start=False)
    a = tuple(float(c) for c in a_wall)

    def trajectory(t):
        aa = jnp.asarray(a)
        return 0.5 * aa * t**2, aa * t, aa

    return scene, PrescribedMotion("tank", trajectory)


def test_wall_acceleration_enters_the_wall_pressure_as_g_minus_a():
    scene, motion = _accelerated((0.0, 3.0))
    nbrs = scene.search.allocate(scene.particles.position, scene.particles.h)
    init, _ = kick_drift_kick(scene.scheme, scene.search, scene.stepper, (motion,))
    moving = init(scene.particles, nbrs, scene.params)
    g = np.asarray(scene.params.gravity) - np.array([0.0, 3.0])
    still = kick_drift_kick(scene.scheme, scene.search, scene.stepper)[0](
        scene.particles, nbrs, scene.with_params(gravity=g).params)
    w = scene.scheme.layout.walls
    np.testing.assert_allclose(np.asarray(moving.particles.pressure[w]), np.asarray(still.particles.pressure[w]),
                               rtol=1e-12, atol=1e-9)
    np.testing.assert_allclose(np.asarray(moving.acceleration[w]), np.broadcast_to([0.0, 3.0], (w.stop - w.start, 2)))
    assert np.asarray(moving.particles.pressure[w]).max() > 0


def test_prescribed_motion_moves_the_wall_block_exactly():
    scene, motion = _accelerated((0.5, 2.0))
    nbrs = scene.search.allocate(scene.particles.position, scene.particles.h)
    init, step = kick_drift_kick(scene.scheme, scene.search, scene.stepper, (motion,))
    s0 = init(scene.particles, nbrs, scene.params)
    s, _, _ = jax.jit(lambda s_: run_steps(step, s_, scene.params, 10))(s0)
    t = float(s.time)
    w = scene.scheme.layout.walls
    x0 = np.asarray(scene.particles.position[w])
    np.testing.assert_allclose(np.asarray(s.particles.position[w]), x0 + 0.5 * np.array([0.5, 2.0]) * t**2,
                               rtol=0, atol=1e-12)
    np.testing.assert_allclose(np.asarray(s.particles.velocity[w]), np.broadcast_to([0.5 * t, 2.0 * t], x0.shape),
                               rtol=1e-12)


def test_adaptive_step_is_the_smallest_limit():
    """dt of the first step = min(0.25 min h/(c+|v|), 0.125 min h^2 rho/mu, 0.25 min sqrt(h/|a|)), by hand."""
    scene = jsph.make_scene("taylor_green", dx=1 / 10, dtype="float64")
    nbrs = scene.search.allocate(scene.particles.position, scene.particles.h)
    ts = AdaptiveStep()
    init, step = kick_drift_kick(scene.scheme, scene.search, ts)
    s0 = init(scene.particles, nbrs, scene.params)
    p = s0.particles
    prm = scene.params
    h, rho, v = np.asarray(p.h), np.asarray(p.density), np.asarray(p.velocity)
    c = float(prm.c0[0]) * (rho / float(prm.rho0[0])) ** 3.0
    acoustic = 0.25 * np.min(h / (c + np.linalg.norm(v, axis=1)))
    viscous = 0.125 * np.min(h**2 * rho / float(prm.viscosity[0]))
    force = 0.25 * np.min(np.sqrt(h / np.linalg.norm(np.asarray(s0.acceleration), axis=1)))
    _, info = step(s0, prm)
    assert float(info.dt) == pytest.approx(min(acoustic, viscous, force), rel=1e-12)
    lim = ts.limits(scene.scheme, s0, prm)
    assert float(lim["acoustic"]) == pytest.approx(acoustic, rel=1e-12)


def test_run_core_ends_exactly_at_t_stop_and_skips_the_rest():
    scene = jsph.make_scene("taylor_green", dx=1 / 10, dtype="float64")
    nbrs = scene.search.allocate(scene.particles.position, scene.particles.h)
    init, step = kick_drift_kick(scene.scheme, scene.search, FixedStep(scene.dt))
    s0 = init(scene.particles, nbrs, scene.params)
    t_stop = 3.5 * scene.dt
    s, _, info = jax.jit(lambda s_: run_steps(step, s_, scene.params, 6, t_stop=t_stop))(s0)
    assert float(s.time) == t_stop and int(s.step) == 4
    assert np.asarray(info.active).tolist() == [True] * 4 + [False] * 2
    np.testing.assert_allclose(np.asarray(info.dt)[:4], [scene.dt] * 3 + [0.5 * scene.dt], rtol=1e-12)


def test_bodies_pytree_is_empty_without_bodies():
    scene = jsph.make_scene("taylor_green", dx=1 / 10)
    out = jsph.rollout(scene, scene.params, 2)
    assert bool(out.ok)
    b = jsph.Bodies.empty(2)
    assert b.n == 0 and b.orientation.shape == (0, 1) and jsph.Bodies.empty(3).orientation.shape == (0, 4)
    assert isinstance(eqx.filter(b, eqx.is_array), jsph.Bodies)


def test_scene_builder_names_wall_blocks_and_takes_motions():
    """A user scene: tank and obstacle are named layout blocks; a lid-driven cavity's lid is a sliding block."""
    from jsph.integrator import SlidingWall
    from jsph.scenes import SceneBuilder

    b = SceneBuilder("cavity", given={"dx": 0.1}, dim=2)
    b.material(rho0=1.0, c0=10.0, nu=0.01)
    b.fluid([0.0, 0.0], [1.0, 1.0])
    b.tank([0.0, 0.0], [1.0, 1.0], open_top=False)
    b.obstacle([0.4, 0.4], [0.6, 0.6])
    sc = b.build(t_end=0.01, motions=(SlidingWall("obstacle0", (1.0, 0.0)),))
    names = [blk.name for blk in sc.scheme.layout.blocks]
    assert names == ["fluid", "tank", "obstacle0"]
    out = jsph.rollout(sc, sc.params, 2)
    rows = sc.scheme.layout.block("obstacle0").rows
    np.testing.assert_allclose(np.asarray(out.final.velocity[rows]), np.broadcast_to([1.0, 0.0], (rows.stop - rows.start, 2)))
    np.testing.assert_array_equal(np.asarray(out.final.position[rows]), np.asarray(sc.particles.position[rows]))
    with pytest.raises(ValueError, match="motion: block 'fluid' is a fluid block"):
        SlidingWall("fluid", (1.0, 0.0)).apply(sc.scheme.layout, sc.particles, jnp.zeros_like(sc.particles.position),
                                               0.0, 1.0)
