"""Rigid bodies: loads equal and opposite to the fluid's, momentum of fluid + bodies conserved, buoyancy,
prescribed motion, rotations, penetration count, resume and gradients through a rollout."""

from __future__ import annotations

import dataclasses
import math

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest
from conftest import run_quiet

import jsph
from jsph.bodies import Bodies, rotate, rotation_matrix
from jsph.scenes import Material, SceneBuilder


def _pool_with_body(*, gravity=None, free=(1, 1, 1), velocity=(0.0, 0.0), fluid_velocity=None, walls=False,
                    dx=0.05, delta=0.0, laminar=False):
    """A fluid block with a square-ish body in it (no tank unless ``walls``), float64."""
    from jsph.physics import ArtificialViscosity, Continuity, DensityDiffusion, LaminarViscosity, PressureGradient

    b = SceneBuilder("pool", given={"dtype": "float64"}, dim=2, default_dx=dx, gravity=gravity)
    b.material(Material(rho0=1000.0, c0=20.0, nu=1e-3 if laminar else 0.0))
    b.fluid((0.0, 0.0), (1.0, 0.6), velocity=fluid_velocity,
            density=(lambda x: 1000.0 * (1 + 0.01 * np.sin(7 * x[:, 0]) * np.cos(5 * x[:, 1]))))
    if walls:
        b.tank((0.0, 0.0), (1.0, 0.8), open_top=True)
    b.body([(0.4, 0.2), (0.62, 0.25), (0.58, 0.45), (0.38, 0.4)], mass=30.0, velocity=velocity, free=free)
    terms = [Continuity(), *([DensityDiffusion()] if delta else []), PressureGradient(), ArtificialViscosity(),
             *([LaminarViscosity()] if laminar else [])]
    return b.build(t_end=0.05, alpha=0.1, delta=delta, u_ref=1.0, terms=terms)


def _evaluate(scene):
    """(particles, derivatives) of one right-hand side at the initial state (body rows placed, BC applied)."""
    from jsph.driver.chunk import init_run

    state, _ = init_run(scene)
    p, d = scene.scheme.rhs(state.particles, state.nbrs, scene.params, state.particles.velocity, None,
                            wall_acceleration=state.acceleration[scene.scheme.layout.boundary])
    return state, p, d


@pytest.mark.parametrize("laminar", [False, True])
def test_body_loads_are_equal_and_opposite_to_the_fluid_forces(laminar):
    """No walls and no gravity: sum_i m_i a_i (fluid) + sum_j F_j (body particles) = 0 (every momentum pair
    term is symmetric), and the moments too for the central terms (pressure, Monaghan viscosity; Morris'
    laminar term is along v_ij, not x_ij, and does not conserve angular momentum). Float64: round-off only
    (1e-12 of the largest)."""
    scene = _pool_with_body(fluid_velocity=lambda x: np.stack([np.sin(3 * x[:, 1]), 0.5 * np.cos(2 * x[:, 0])], 1),
                            laminar=laminar)
    state, p, d = _evaluate(scene)
    lay = scene.scheme.layout
    m = np.asarray(p.mass[lay.fluid])[:, None]
    f_fluid = m * np.asarray(d.acceleration)
    f_body = np.asarray(d.body_force)
    scale = np.abs(f_fluid).sum()
    assert np.abs(f_body).sum() > 1e-3 * scale, "the body feels the fluid"
    np.testing.assert_allclose(f_fluid.sum(0) + f_body.sum(0), 0.0, atol=1e-12 * scale)
    x = np.asarray(p.position)
    moment = lambda r, f: r[:, 0] * f[:, 1] - r[:, 1] * f[:, 0]  # noqa: E731
    total = moment(x[lay.fluid], f_fluid).sum() + moment(x[lay.bodies], f_body).sum()
    if not laminar:
        assert abs(total) < 1e-12 * scale


def test_free_body_conserves_momentum_of_fluid_and_body():
    """Gravity off, a free body hit by a moving fluid: linear and angular momentum of fluid + body are
    constant through 60 KDK steps (float64: round-off, 1e-10 relative), and the body did move and turn."""
    scene = _pool_with_body(fluid_velocity=lambda x: np.stack([1.0 - x[:, 0], 0.3 * np.sin(4 * x[:, 0])], 1),
                            delta=0.1)
    from jsph.driver.chunk import init_run, run_chunk

    state0, _ = init_run(scene)
    state, _ = run_chunk(scene.scheme, scene.search, scene.stepper, tuple(scene.motions), state0, scene.params, 60,
                         jnp.asarray(1e9))
    assert int(state.nbrs.overflow) == 0 and int(state.step) == 60
    lay = scene.scheme.layout
    p0 = scene.particles

    def momenta(x, v, m, bodies):
        f = lay.fluid
        lin = (m[f, None] * v[f]).sum(0) + bodies["mass"] * bodies["velocity"]
        ang = (m[f] * (x[f, 0] * v[f, 1] - x[f, 1] * v[f, 0])).sum()
        X, V = bodies["position"], bodies["velocity"]
        ang += bodies["mass"] * (X[0] * V[1] - X[1] * V[0]) + bodies["inertia"] * bodies["omega"]
        return lin, ang

    rigid = [mo for mo in scene.motions if isinstance(mo, jsph.integrator.RigidBodies)][0]
    b0 = rigid.initial
    body0 = {"mass": float(b0.mass[0]), "velocity": np.asarray(b0.velocity[0]), "position": np.asarray(b0.position[0]),
             "inertia": float(b0.inertia[0, 0, 0]), "omega": float(b0.angular_velocity[0, 0])}
    l0, a0 = momenta(np.asarray(p0.position), np.asarray(p0.velocity), np.asarray(p0.mass), body0)
    bf = state.bodies
    body1 = {"mass": float(bf.mass[0]), "velocity": np.asarray(bf.velocity[0]), "position": np.asarray(bf.position[0]),
             "inertia": float(bf.inertia[0, 0, 0]), "omega": float(bf.angular_velocity[0, 0])}
    p1 = state.particles
    l1, a1 = momenta(np.asarray(p1.position), np.asarray(p1.velocity), np.asarray(p1.mass), body1)
    scale = float(np.sum(np.asarray(p0.mass)[lay.fluid] * np.linalg.norm(np.asarray(p0.velocity)[lay.fluid], axis=1)))
    np.testing.assert_allclose(l1, l0, atol=1e-10 * scale)
    assert abs(a1 - a0) < 1e-10 * scale
    assert np.linalg.norm(body1["velocity"]) > 1e-3 and abs(body1["omega"]) > 1e-4, "the body was pushed"


def _buoy_scene(mass=50.0, free=(0, 0, 0), **given):
    G = 9.81
    b = SceneBuilder("buoy", given={"dtype": "float64", **given}, dim=2, default_dx=0.02, gravity=(0.0, -G))
    b.material(rho0=1000.0, c0=30.0)
    b.fluid((0.0, 0.0), (1.2, 0.6), density="hydrostatic")
    b.tank((0.0, 0.0), (1.2, 0.9), open_top=True)
    b.body([(0.4, 0.3), (0.8, 0.3), (0.8, 0.8), (0.4, 0.8)], mass=mass, free=free)  # 0.3 m submerged
    return b.build(t_end=0.1, alpha=0.1, delta=0.1, u_ref=1.0)


def test_body_probes_read_the_pressure_on_the_body_and_move_with_it():
    """Probes on the held box: at mid-depth of its side face the hydrostatic rho g 0.15 within 1 %; at the
    centre of its bottom face rho g 0.3 within 6 %: the Shepard interpolation sees the fluid on one side
    only, so it reads the pressure ~h/2 below the face (first order in h: rho g 0.5 * 1.23 dx = +4 % here;
    measured +4.1 %). The points are stored as body-frame offsets: X0 + offset is the given point."""
    from jsph.driver.chunk import init_run
    from jsph.driver.probes import ProbeSampler

    scene = _buoy_scene(body_probes="0.6,0.3;0.8,0.45")
    state, _ = init_run(scene)
    sampler = ProbeSampler(scene)
    sampler.sample(state)
    _, p = sampler.take()
    assert p.shape == (1, 2)
    assert p[0, 0] == pytest.approx(1000.0 * 9.81 * 0.3, rel=0.06), p
    assert p[0, 0] > 1000.0 * 9.81 * 0.3, "one-sided: biased towards the deeper fluid"
    assert p[0, 1] == pytest.approx(1000.0 * 9.81 * 0.15, rel=0.01), p  # mid-depth on the right face
    from jsph.driver.probes import _body_offsets

    off = _body_offsets(scene, np.array([[0.6, 0.3]]))
    X0 = np.asarray(state.bodies.position[0])
    np.testing.assert_allclose(X0 + off[0], [0.6, 0.3], atol=1e-12)
    with pytest.raises(ValueError, match="body_probes"):
        ProbeSampler(jsph.make_scene("hydrostatic", dx=0.1, body_probes="0.5,0.5", quiet_start=False))


def test_held_body_feels_archimedes_buoyancy():
    """A body held in still hydrostatic water (free = 0): the vertical fluid force equals rho g times the
    submerged area (Archimedes) within 1 % (the issue's equilibrium-draft target: for a box the draft error
    is the force error; the Adami wall pressure extrapolation over one kernel support at dx = H/30 gives
    0.64 % low), and the horizontal force is small."""
    G = 9.81
    scene = _buoy_scene()  # a 0.4 m wide box, 0.3 m below the free surface
    state, _, _ = _evaluate(scene)
    fx, fy = np.asarray(state.bodies.force[0])
    archimedes = 1000.0 * G * 0.4 * 0.3
    assert fy == pytest.approx(archimedes, rel=0.01), (fy, archimedes)
    assert abs(fx) < 0.01 * archimedes


def test_floating_body_at_the_archimedes_draft_stays_at_rest():
    """A box 0.4 m wide, free to heave, with the mass of the water its 0.3 m draft displaces (120 kg/m), in
    still hydrostatic water: it stays at rest. Over 0.2 s (an eighth of its heave period, ~1.5 s with the
    added mass) a buoyancy error e moves it by at most e g t^2 / 2: < 0.6 % of the draft (1.8 mm) means
    e < ~1 %, i.e. the equilibrium draft matches Archimedes within 1 % (the issue's target; measured over
    0.25 s: 0.15 mm, 0.05 % of the draft; the held box's force is 0.64 % low)."""
    scene = _buoy_scene(mass=1000.0 * 0.4 * 0.3, free=(0, 1, 0), time_step="fixed")
    n = int(round(0.2 / scene.dt))
    out = jsph.rollout(scene, n_steps=n)
    assert int(out.bad) == 0
    y = np.asarray(out.info.body_position[:, 0, 1])
    v = np.asarray(out.info.body_velocity[:, 0, 1])
    y0 = 0.55  # the centroid of the box 0.3 .. 0.8 m
    assert np.max(np.abs(y - y0)) < 0.006 * 0.3, np.max(np.abs(y - y0))
    assert np.max(np.abs(v)) < 0.01 * 9.81 * 0.2, np.max(np.abs(v))  # e g t with e = 1 %


def test_prescribed_body_moves_at_its_velocity(tmp_path):
    """wedge_entry: every degree of freedom fixed, so the wedge keeps (vx, -V) exactly while the fluid pushes
    it; its particles stay rigid (pairwise distances unchanged), the force on it is upwards and grows,
    and no fluid particle gets inside it over a short impact."""
    scene = jsph.make_scene("wedge_entry", dx=0.03, vx=0.5, heel=10.0, t_end=0.008,
                            body_probes="1.273,1.1193")  # on the starboard face, 1.9 cm above the water at t = 0
    s = run_quiet(scene, str(tmp_path), n_frames=4)
    assert s.stopped is None
    from jsph.io.hdf5 import read_probes

    pr = read_probes(s.h5_path)
    # t = 0: above the water, only the fluid within one support (7 cm) below feeds the Shepard estimate
    assert pr["n_body_probes"] == 1 and pr["pressure"][0, 0] < 1000 * 9.81 * 0.074
    # 2 cm under water at the end: hydrostatic would be ~200 Pa; the slamming pressure is of order rho V^2
    assert pr["pressure"][-1, 0] > 0.1 * 1000 * 5.0**2, pr["pressure"][:, 0]
    from jsph.io.hdf5 import read_diagnostics

    d = read_diagnostics(s.h5_path)
    v = d["body_velocity"][:, 0]
    np.testing.assert_allclose(v, np.tile([0.5, -5.0], (len(v), 1)), rtol=1e-6)
    x = d["body_position"][:, 0]
    np.testing.assert_allclose(x[-1] - x[0], np.array([0.5, -5.0]) * d["time"][-1], rtol=1e-4)
    fy = d["body_force"][:, 0, 1]
    assert fy[-1] > fy[1] > 0, fy
    assert np.all(d["n_penetrated"] == 0)
    import h5py

    with h5py.File(s.h5_path) as f:
        body = f["particles/kind"][0] == jsph.BODY
        a, b = f["particles/position"][0][body], f["particles/position"][-1][body]
    da = np.linalg.norm(a[:, None] - a[None], axis=-1)
    db = np.linalg.norm(b[:, None] - b[None], axis=-1)
    np.testing.assert_allclose(db, da, atol=1e-5)


def test_rotations_2d_and_quaternions_stay_normalised():
    """rotate(): 2D angle + omega dt; 3D exact quaternion rotation (|q| = 1 after 10^4 random turns, R
    orthonormal, and a turn of pi/2 about z maps x to y)."""
    q = jnp.asarray([[1.0, 0.0, 0.0, 0.0]], jnp.float64)
    key = jax.random.PRNGKey(0)
    w = jax.random.normal(key, (10_000, 1, 3), jnp.float64)
    q = jax.lax.fori_loop(0, 10_000, lambda i, q: rotate(q, w[i], 0.01), q)
    assert abs(float(jnp.linalg.norm(q)) - 1.0) < 1e-12
    r = rotation_matrix(q)[0]
    np.testing.assert_allclose(np.asarray(r @ r.T), np.eye(3), atol=1e-12)
    q90 = rotate(jnp.asarray([[1.0, 0, 0, 0]], jnp.float64), jnp.asarray([[0, 0, math.pi / 2]], jnp.float64), 1.0)
    np.testing.assert_allclose(np.asarray(rotation_matrix(q90)[0] @ jnp.array([1.0, 0, 0])), [0, 1, 0], atol=1e-12)
    a = rotate(jnp.asarray([[0.3]]), jnp.asarray([[2.0]]), 0.1)
    assert float(a[0, 0]) == pytest.approx(0.5)
    r2 = rotation_matrix(jnp.asarray([[math.pi / 2]], jnp.float64))[0]
    np.testing.assert_allclose(np.asarray(r2 @ jnp.array([1.0, 0.0])), [0, 1], atol=1e-12)


def test_bodies_create_checks_its_input():
    with pytest.raises(ValueError, match="mass"):
        Bodies.create(position=[[0, 0]], velocity=[0, 0], mass=[-1], inertia=[1], offset=[[0, 0]], particle_body=[0])
    with pytest.raises(ValueError, match="inertia"):
        Bodies.create(position=[[0, 0]], velocity=[0, 0], mass=[1], inertia=[0], offset=[[0, 0]], particle_body=[0])
    with pytest.raises(ValueError, match="free"):
        Bodies.create(position=[[0, 0]], velocity=[0, 0], mass=[1], inertia=[1], offset=[[0, 0]], particle_body=[0],
                      free=[[0.5, 1, 1]])
    b = SceneBuilder("x", dim=2, default_dx=0.1)
    b.material(rho0=1000.0, c0=10.0)
    with pytest.raises(ValueError, match="mass"):
        b.body([(0, 0), (1, 0), (0, 1)], mass=0.0)
    with pytest.raises(ValueError, match="polygon"):
        b.body([(0, 0), (1, 0)], mass=1.0)


def test_body_parameters_are_checked_where_they_are_set(tmp_path):
    """Params.body_* leaves: one-line errors naming the leaf and the valid range, for with_params and
    calibrate; the scene's values are the body's (mass, inertia, velocity, orientation)."""
    from jsph.calibration import target_from_spec

    scene = jsph.make_scene("wedge_drop", dx=0.06)
    p = scene.params
    assert p.body_mass.shape == (1,) and float(p.body_mass[0]) == 94.0
    np.testing.assert_allclose(np.asarray(p.body_velocity), [[0.0, -5.05]], rtol=1e-6)
    assert p.body_inertia.shape == (1, 1, 1) and p.body_orientation.shape == (1, 1)
    assert jsph.make_scene("dam_break", a=0.1, dx=0.0125).params.body_mass.shape == (0,)
    with pytest.raises(ValueError, match="body_mass.*> 0"):
        scene.with_params(body_mass=[-1.0])
    with pytest.raises(ValueError, match="body_inertia.*positive definite"):
        scene.with_params(body_inertia=[[[0.0]]])
    with pytest.raises(ValueError, match="body_mass: expected 1 value"):
        scene.with_params(body_mass=[1.0, 2.0])
    with pytest.raises(ValueError, match="body_mass.*no rigid body"):
        jsph.calibrate(jsph.make_scene("dam_break", a=0.1, dx=0.0125), "body_mass", lambda out, p0: 0.0, n_steps=2)
    h5 = tmp_path / "x.h5"
    h5.write_bytes(b"")
    with pytest.raises(ValueError, match="body_velocity, body_position, body_force"):
        target_from_spec(f"{h5}:speed", scene)


def test_resume_with_a_free_body_is_bit_identical(tmp_path):
    """The bodies' state is part of every frame's restart state: a run cut half-way and resumed equals
    the uninterrupted one, body series included."""
    from jsph.io.hdf5 import read_diagnostics

    scene = jsph.make_scene("wedge_drop", dx=0.04, t_end=0.004)
    full = run_quiet(scene, str(tmp_path / "full"), n_frames=4)
    run_quiet(scene, str(tmp_path / "cut"), t_end=0.002, n_frames=2)
    res = run_quiet(scene, str(tmp_path / "cut"), n_frames=4, resume=True)
    a, b = read_diagnostics(full.h5_path), read_diagnostics(res.h5_path)
    for k in ("body_position", "body_velocity", "body_force", "time"):
        np.testing.assert_array_equal(a[k], b[k], err_msg=k)
    assert a["body_velocity"][-1, 0, 1] > a["body_velocity"][0, 0, 1], "the water slowed the wedge"


def test_gradient_of_the_wedge_speed_wrt_its_mass_and_entry_velocity_matches_finite_differences():
    """d(wedge speed after 40 steps)/d(body_mass) and /d(initial vertical velocity), both Params leaves,
    through the rollout; float64, fixed step, against central differences (relative step 1e-4, error
    O(eps^2) ~ 1e-8 of the derivative): 1e-4 agreement."""
    scene = jsph.make_scene("wedge_drop", dx=0.05, dtype="float64", time_step="fixed")
    fn = jsph.make_rollout(scene, 40)
    base = scene.params

    def speed(mass, v0):
        p = eqx.tree_at(lambda q: (q.body_mass, q.body_velocity), base,
                        (jnp.reshape(mass, (1,)), base.body_velocity.at[0, 1].set(v0)))
        return fn(p).info.body_velocity[-1, 0, 1]

    m0, v0 = jnp.asarray(94.0, jnp.float64), jnp.asarray(-5.05, jnp.float64)
    g_m, g_v = (float(g) for g in jax.grad(speed, argnums=(0, 1))(m0, v0))
    fd_m = (float(speed(m0 + 94e-4, v0)) - float(speed(m0 - 94e-4, v0))) / (2 * 94e-4)
    fd_v = (float(speed(m0, v0 + 5.05e-4)) - float(speed(m0, v0 - 5.05e-4))) / (2 * 5.05e-4)
    assert g_m == pytest.approx(fd_m, rel=1e-4, abs=1e-9), (g_m, fd_m)
    assert g_v == pytest.approx(fd_v, rel=1e-4, abs=1e-9), (g_v, fd_v)
    assert g_m < 0, "a heavier wedge keeps more of its (negative) vertical velocity"
    assert 0 < g_v < 1, "a faster entry is still faster after 40 steps, but the water takes part of it"


@pytest.mark.slow  # ~50 s: 15 loss-and-gradient evaluations (also run by experiments/calibrate_body_mass.py)
def test_twin_calibration_recovers_the_wedge_mass_from_its_velocity_trace():
    """Twin experiment: the vertical velocity of a 94 kg wedge_drop run (every 3rd of 30 steps) is the
    target; ``calibrate`` starts from 130 kg and fits ``body_mass`` by gradient through the rollout.
    The synthetic trace is exact, so the optimum is 94 kg; 0.5 % allows the optimiser's last step
    (the loss is ~1e-5 x (dm/m)^2 around it, Adam's steps shrink with the cosine schedule)."""
    from jsph.calibration import BodySeriesTarget

    scene = jsph.make_scene("wedge_drop", dx=0.05, dtype="float64", time_step="fixed")
    n = 30
    out = jsph.rollout(scene, n_steps=n)
    t, v = np.asarray(out.info.time), np.asarray(out.info.body_velocity[:, 0, 1])
    target = BodySeriesTarget("twin: wedge velocity at 94 kg", t[::3], v[::3], "body_velocity", 0, 1)
    res = jsph.calibrate(scene.with_params(body_mass=[130.0]), {"body_mass": (40.0, 250.0)}, target, n_steps=n,
                         iterations=14, learning_rate=0.5, progress=False)
    assert res.stopped is None
    assert res.values["body_mass"][0] == pytest.approx(94.0, rel=5e-3), res.history[-1]
    assert res.history[0]["loss"] > 1e3 * res.loss, "the fit reduced the loss by orders of magnitude"


@dataclasses.dataclass(frozen=True)
class _Ball:
    """A sphere of radius r about the body-frame origin (a hashable inside test)."""

    r: float

    def __call__(self, p):
        return np.sum(np.asarray(p) ** 2, axis=1) <= self.r**2


def test_free_3d_body_conserves_momentum_and_turns():
    """3D, gravity off: a free off-centre ball (6-DOF, anisotropic inertia) in a moving fluid. Linear momentum
    of fluid + body is conserved to round-off (1e-10); angular momentum (fluid + M X x V + I_w omega) to
    1e-6 relative (the explicit Euler-equation update of omega is second order, not exactly conservative
    in 3D), the quaternion stays normalised and the body turns."""
    from jsph.driver.chunk import init_run, run_chunk

    b = SceneBuilder("pool3d", given={"dtype": "float64"}, dim=3, default_dx=0.1)
    b.material(rho0=1000.0, c0=20.0)
    b.fluid((0.0, 0.0, 0.0), (1.2, 1.2, 1.2),
            velocity=lambda x: np.stack([np.sin(2 * x[:, 2]), 0.3 * np.cos(2 * x[:, 0]), 0.2 * x[:, 1]], 1))
    b.solid(_Ball(0.25), (-0.3, -0.3, -0.3), (0.3, 0.3, 0.3), mass=40.0, inertia=np.diag([1.0, 1.5, 2.0]),
            position=(0.55, 0.62, 0.6), orientation=(0.9, 0.1, 0.3, 0.0))
    scene = b.build(t_end=0.05, alpha=0.1, u_ref=1.0)
    state0, _ = init_run(scene)
    state, _ = run_chunk(scene.scheme, scene.search, scene.stepper, tuple(scene.motions), state0, scene.params, 30,
                         jnp.asarray(1e9))
    assert int(state.nbrs.overflow) == 0

    def momenta(st):
        p, bd = st.particles, st.bodies
        f = scene.scheme.layout.fluid
        m, x, v = np.asarray(p.mass)[f], np.asarray(p.position)[f], np.asarray(p.velocity)[f]
        M, X, V = float(bd.mass[0]), np.asarray(bd.position[0]), np.asarray(bd.velocity[0])
        rot = np.asarray(rotation_matrix(bd.orientation))[0]
        iw = rot @ np.asarray(bd.inertia[0]) @ rot.T
        lin = (m[:, None] * v).sum(0) + M * V
        ang = np.cross(x, m[:, None] * v).sum(0) + M * np.cross(X, V) + iw @ np.asarray(bd.angular_velocity[0])
        return lin, ang, float((m * np.linalg.norm(v, axis=1)).sum())

    l0, a0, scale = momenta(state0)
    l1, a1, _ = momenta(state)
    np.testing.assert_allclose(l1, l0, atol=1e-10 * scale)
    np.testing.assert_allclose(a1, a0, atol=1e-6 * scale)
    q = np.asarray(state.bodies.orientation[0])
    assert abs(np.linalg.norm(q) - 1) < 1e-12
    assert np.linalg.norm(np.asarray(state.bodies.angular_velocity[0])) > 1e-4


def test_rotation_gradient_at_rest_and_partly_fixed_rotations():
    """d rotate / d omega is finite at omega = 0 (a 3D body at rest differentiates); a 3D body free to turn
    about z only gets alpha = (0, 0, T_z / I_zz) even when its inertia couples z with x (the fixed axes are
    constraints, not just masked)."""
    from jsph.integrator.rigid import RigidBodies

    q = jnp.asarray([[1.0, 0.0, 0.0, 0.0]], jnp.float64)
    g = jax.grad(lambda w: jnp.sum(rotate(q, w, 0.1) * jnp.arange(4.0)))(jnp.zeros((1, 3), jnp.float64))
    assert np.all(np.isfinite(np.asarray(g)))
    inertia = np.array([[2.0, 0.0, 0.5], [0.0, 3.0, 0.0], [0.5, 0.0, 4.0]])
    b = Bodies.create(position=[[0, 0, 0]], velocity=[0, 0, 0], mass=[1.0], inertia=inertia, offset=[[0, 0, 0]],
                      particle_body=[0], free=[[1, 1, 1, 0, 0, 1]], dtype=jnp.float64)
    b = eqx.tree_at(lambda x: x.torque, b, jnp.asarray([[1.0, 2.0, 3.0]]))
    _, alpha = RigidBodies(b, gravity=False).accelerations(b, None)
    np.testing.assert_allclose(np.asarray(alpha[0]), [0.0, 0.0, 3.0 / 4.0], atol=1e-14)
    with pytest.raises(ValueError, match="inertia"):
        Bodies.create(position=[[0, 0, 0]], velocity=[0, 0, 0], mass=[1.0], inertia=[[1, 0.5, 0], [0, 1, 0], [0, 0, 1]],
                      offset=[[0, 0, 0]], particle_body=[0])
    with pytest.raises(ValueError, match="orientation"):
        Bodies.create(position=[[0, 0, 0]], velocity=[0, 0, 0], mass=[1.0], inertia=[1, 1, 1], offset=[[0, 0, 0]],
                      particle_body=[0], orientation=[0, 0, 0, 0])
    with pytest.raises(ValueError, match="heel"):
        jsph.make_scene("wedge_entry", dx=0.05, beta=10.0, heel=15.0)
