"""Multiphase: Hu & Adams (2006) pair forms with two materials, CSF surface tension (Adami et al. 2010),
per-material conservation, the Laplace pressure jump, gradients through a bubble rollout, a short TC1 run."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from conftest import run_quiet

import jsph
from jsph.kernels import CubicSpline
from jsph.physics.multiphase import multiphase_pressure, multiphase_viscosity
from jsph.physics.pairs import PairGeometry
from jsph.physics.view import ParticleView


def _view(rng, material, dim=2):
    rho = np.where(material == 0, 1000.0, 1.0) * rng.uniform(0.95, 1.05)
    dx = rng.uniform(0.01, 0.03)
    return ParticleView(rho=jnp.float64(rho), p=jnp.float64(rng.uniform(0, 2000)), v=jnp.asarray(rng.normal(size=dim)),
                        v_visc=jnp.asarray(rng.normal(size=dim)), m=jnp.float64(rho * dx**dim), c=jnp.float64(10.0),
                        mu=jnp.float64(10.0 if material == 0 else 0.1), rho0=jnp.float64(rho), fluid=jnp.float64(1.0),
                        material=jnp.int32(material), h=jnp.float64(1.23 * dx), w_dx=jnp.float64(1.0))


def _geom(xi, xj, hi, hj, sign=1.0):
    k = CubicSpline()
    dx = jnp.asarray(xi - xj)
    r = jnp.linalg.norm(dx)
    h = 0.5 * (hi + hj)
    return PairGeometry(j=jnp.int32(0), mask=jnp.bool_(True), dx=dx, r=r, h=h, w=k.w(r, h, 2),
                        grad_w=k.grad_w(dx, r, h, 2))


@pytest.mark.parametrize("mats", [(0, 1), (1, 0), (0, 0), (1, 1)])
def test_multiphase_pair_forces_are_antisymmetric_with_two_materials(mats):
    """m_i a_ij = -m_j a_ji for the pressure and viscosity pair values, water-air at ~1000:1, different
    spacings and h (variable h: h_ij is symmetric): linear momentum is conserved pair by pair (float64,
    round-off only)."""
    rng = np.random.default_rng(7 + mats[0] * 2 + mats[1])
    for _ in range(5):
        pi, pj = _view(rng, mats[0]), _view(rng, mats[1])
        xi, xj = rng.uniform(0, 0.01, 2), rng.uniform(0, 0.01, 2)
        gij = _geom(xi, xj, pi.h, pj.h)
        gji = _geom(xj, xi, pj.h, pi.h)
        for vol in ("product", "squares"):
            for f in (multiphase_pressure, multiphase_viscosity):
                fij = pi.m * f(pi, pj, gij, volumes=vol)
                fji = pj.m * f(pj, pi, gji, volumes=vol)
                scale = float(jnp.max(jnp.abs(fij))) + 1e-300
                np.testing.assert_allclose(np.asarray(fij + fji) / scale, 0.0, atol=1e-12)


def _uniform_pressure_response(volumes: str, graded: float):
    """Fluid rows' first right-hand side (float64, TC1 box at rest, one fluid: the bubble has the liquid's
    density and EOS, sigma = 0) and its change per 1000 Pa of background pressure."""
    import dataclasses

    import equinox as eqx

    from jsph.driver.chunk import init_run

    sc = jsph.make_scene("hysing_tc1", dx=0.025, graded=graded, volumes=volumes, rho_light=1000.0, c0_light=14.0,
                         mu_light=10.0, sigma=0.0, dtype="float64", time_step="fixed")

    def acc(scene):
        st, _ = init_run(scene)
        _, d = scene.scheme.rhs(st.particles, st.nbrs, scene.params, st.particles.velocity, None)
        return np.asarray(d.acceleration)[: scene.scheme.n_fluid]

    pb = sc.params.background_pressure
    a0 = acc(sc)
    a1 = acc(dataclasses.replace(sc, params=eqx.tree_at(lambda p: p.background_pressure, sc.params, pb + 1000.0)))
    return a0, np.linalg.norm(a1 - a0, axis=1)


def test_product_volumes_match_hu_adams_on_uniform_models_and_balance_graded_ones_better():
    """``volumes="product"`` (2 V_i V_j, the default) against Hu & Adams's V_i^2 + V_j^2. Uniform model: the
    same right-hand side to 0.01 m/s^2 (measured 0.0037, at the walls): the weights differ by (V_i - V_j)^2 /
    (2 V_i V_j) ~ 5e-5 where a wall row's volume m_w / rho_w is 1 % off the fluid's (its Adami density), times
    one-sided pair sums of order p / (rho h) ~ 70 m/s^2. Graded model (ratio 3, dx_min = r0 / 10): the push
    of a uniform pressure (the particle distribution's zeroth-order error) is smaller with the product, whose
    residual is 2 p_i / rho_i sum_j V_j grad W_ij:
    measured 90th percentile 1.21 vs 1.33 m/s^2 per 1000 Pa, maximum 2.42 vs 3.07 (in 3D 0.73 vs 1.67);
    asserted 5 % / 15 % better, well inside the measured 9 % / 21 %."""
    au, _ = _uniform_pressure_response("product", 1.0)
    aus, _ = _uniform_pressure_response("squares", 1.0)
    np.testing.assert_allclose(au, aus, atol=0.01)
    _, dp = _uniform_pressure_response("product", 3.0)
    _, ds = _uniform_pressure_response("squares", 3.0)
    assert np.percentile(dp, 90) < 0.95 * np.percentile(ds, 90)
    assert dp.max() < 0.85 * ds.max()


def _droplet(**kw):
    return jsph.make_scene("droplet_2d", dtype="float64", time_step="fixed", **kw)


def test_closed_box_conserves_momentum_and_mass_per_material_at_1000_to_1():
    """Periodic box, no gravity, water with an air droplet (1000:1), random initial velocities, float64, fixed
    dt, 60 steps, sigma = 0: the Hu & Adams terms are antisymmetric, so total momentum stays at its initial
    value to round-off (1e-10 of sum m |v|); masses never change (bit-exact per material)."""
    scene = _droplet(rho_light=1.0, sigma=0.0, background=1.0, c0=2.0, c0_light=20.0)
    rng = np.random.default_rng(0)
    nf = scene.scheme.n_fluid
    v = np.asarray(scene.particles.velocity).copy()
    v[:nf] = 0.01 * rng.normal(size=v[:nf].shape)
    import equinox as eqx

    p0 = eqx.tree_at(lambda q: q.velocity, scene.particles, jnp.asarray(v))
    out = jsph.make_rollout(scene, 60)(scene.params, p0)
    assert bool(out.ok)
    m = np.asarray(p0.mass)[:nf]
    mom0 = np.sum(m[:, None] * v[:nf], axis=0)
    mom1 = np.sum(m[:, None] * np.asarray(out.final.velocity)[:nf], axis=0)
    scale = np.sum(m * np.linalg.norm(v[:nf], axis=1))
    assert np.all(np.abs(mom1 - mom0) < 1e-10 * scale), (mom0, mom1, scale)
    mat = np.asarray(p0.material)[:nf]
    for k in (0, 1):
        assert np.sum(np.asarray(out.final.mass)[:nf][mat == k]) == np.sum(m[mat == k])
    assert not np.allclose(np.asarray(out.final.velocity)[:nf], v[:nf]), "the flow evolved"


def test_laplace_pressure_jump_develops_from_a_uniform_start(outdir):
    """Static droplet r0 = 0.25, sigma = 1, 1000/1000, started at uniform pressure (quiet_start=False): the CSF
    with the reproducing-divergence curvature builds the jump sigma/r0 = 4 by itself. Mean of the measured
    jump over t in [1, 2] s (it oscillates with the capillary/acoustic modes, period ~0.4 s, mu = 2 damps
    them) within 10 % of theory at r0/dx = 10 (the staircase circle of the lattice and the ~2h-thick CSF
    band; Adami et al. 2010 report a few % at this resolution); spurious velocity below 0.1 sqrt(sigma /
    (rho r0))."""
    scene = jsph.make_scene("droplet_2d", quiet_start=False, c0=2.0, c0_light=2.0, mu_liquid=2.0, mu_light=2.0,
                            t_end=2.0)
    jump, speed = _developed_jump(scene, outdir, n_frames=20, late=1.0)
    assert jump == pytest.approx(4.0, rel=0.10), jump
    assert speed < 0.1 * np.sqrt(1.0 / (1000 * 0.25))


def _developed_jump(scene, outdir, n_frames: int, late: float):
    """(mean Laplace jump, largest speed) of a droplet run over t >= ``late``; the run must not stop."""
    from jsph.io.hdf5 import read_diagnostics

    s = run_quiet(scene, outdir, n_frames=n_frames)
    assert s.stopped is None
    d = read_diagnostics(s.h5_path)
    sel = d["time"] >= late
    return float(np.mean(d["laplace_jump"][sel])), float(np.max(d["max_speed"][sel]))


def test_laplace_pressure_jump_of_a_sphere_develops_in_3d(outdir):
    """The 3D static droplet (a sphere r0 = 0.25, sigma = 1, 1000/1000, uniform start; the 2D test's damping, the
    light phase's default sound speed as in `bubble_study.py laplace3d`; with c0_light = 2 the mean is +6.9 %):
    the same CSF builds the sphere's jump 2 sigma/r0 = 8 (curvature 2/r0: the reproducing divergence carries
    the d). Mean jump over t in [0.75, 1.5] s within 10 % of theory at the scene's default r0/dx = 5 (measured
    +3.8 %, and +0.3 % at r0/dx = 10: `bubble_study.py laplace3d`; 10 % as in 2D, whose resolution is twice
    this one's); spurious velocity below 0.3 sqrt(sigma / (rho r0)) (measured 0.19: a 3D band of two particles
    is coarser than the 2D test's)."""
    scene = jsph.make_scene("droplet_3d", quiet_start=False, c0=2.0, mu_liquid=2.0, mu_light=2.0, t_end=1.5)
    jump, speed = _developed_jump(scene, outdir, n_frames=15, late=0.75)
    assert jump == pytest.approx(8.0, rel=0.10), jump
    assert speed < 0.3 * np.sqrt(1.0 / (1000 * 0.25))


def test_gradients_of_the_bubble_centroid_wrt_surface_tension_and_viscosity_match_finite_differences():
    """d(y_c after 30 steps)/d(sigma) and /d(mu_liquid) through the rollout, hysing_tc1 at r0/dx = 5, float64,
    fixed dt, against central differences (relative step 1e-4: truncation ~1e-8 of the derivative): 1e-4."""
    scene = jsph.make_scene("hysing_tc1", dx=0.05, dtype="float64", time_step="fixed")
    fn = jsph.make_rollout(scene, 30)
    nf = scene.scheme.n_fluid
    light = np.asarray(scene.particles.material)[:nf] == 1
    import equinox as eqx

    def yc(sigma, mu):
        p = eqx.tree_at(lambda q: (q.surface_tension, q.viscosity), scene.params,
                        (sigma, scene.params.viscosity.at[0].set(mu)))
        f = fn(p).final
        vol = f.mass[:nf] / f.density[:nf]
        return jnp.sum(jnp.where(light, vol * f.position[:nf, 1], 0.0)) / jnp.sum(jnp.where(light, vol, 0.0))

    s0, m0 = jnp.float64(24.5), jnp.float64(10.0)
    g_s, g_m = (float(g) for g in jax.grad(yc, argnums=(0, 1))(s0, m0))
    fd_s = (float(yc(s0 * (1 + 1e-4), m0)) - float(yc(s0 * (1 - 1e-4), m0))) / (2e-4 * 24.5)
    fd_m = (float(yc(s0, m0 * (1 + 1e-4))) - float(yc(s0, m0 * (1 - 1e-4)))) / (2e-4 * 10.0)
    assert g_s == pytest.approx(fd_s, rel=1e-4, abs=1e-12), (g_s, fd_s)
    assert g_m == pytest.approx(fd_m, rel=1e-4, abs=1e-12), (g_m, fd_m)
    assert g_m < 0, "a more viscous liquid slows the rise"


def test_short_tc1_run_rises_like_the_reference(outdir):
    """hysing_tc1 at r0/dx = 8 to t = 0.3: the bubble accelerates as the MooNMD series does; rise velocity at
    t = 0.3 within 20 % of the reference 0.134 (the coarse run is slower: measured at r0/dx = 10 -13 % with the
    side walls' full push, -7 % with the normal push of session 15; the velocity rings with the box's acoustic
    mode by +-0.01, docs/multiphase.md), centroid above its start, mass per material unchanged."""
    scene = jsph.make_scene("hysing_tc1", dx=0.25 / 8, t_end=0.3)
    s = run_quiet(scene, outdir, n_frames=6)
    assert s.stopped is None
    from jsph.io.hdf5 import read_diagnostics

    d = read_diagnostics(s.h5_path)
    assert d["bubble_rise_velocity"][-1] == pytest.approx(0.134, rel=0.2)
    assert d["bubble_centroid"][-1, 1] > 0.51
    assert abs(d["bubble_centroid"][-1, 0] - 0.5) < 1e-3, "symmetric"
    np.testing.assert_array_equal(d["material_mass"][-1], d["material_mass"][0])
    assert 0.99 < d["bubble_circularity"][-1] <= 1.0
    from jsph.calibration import CentroidSeriesTarget
    from jsph.calibration._targets import target_from_spec

    tgt = target_from_spec(s.h5_path + ":bubble_centroid", scene)  # the CLI's --target run.h5:bubble_centroid
    assert isinstance(tgt, CentroidSeriesTarget) and len(tgt.times) == len(d["time"])
    np.testing.assert_allclose(tgt.values, d["bubble_centroid"][:, 1])


@pytest.mark.slow  # ~4 min: 12 loss-and-gradient evaluations (experiments/calibrate_bubble_sigma.py runs it too)
def test_twin_calibration_recovers_sigma_from_a_centroid_series():
    """Twin experiment: y_c(t) of a hysing_tc1 run (r0/dx = 5, float64, fixed dt, 400 steps, sigma = 24.5) is the
    target; calibrate starts from sigma = 12. Measured: 24.32 (-0.7 %) after 12 iterations; 2 % allows the
    optimiser's last steps (the loss is ~1e-8 there)."""
    from jsph.calibration import CentroidSeriesTarget
    from jsph.calibration._bubble_target import light_centroid

    scene = jsph.make_scene("hysing_tc1", dx=0.05, dtype="float64", time_step="fixed")
    out = jsph.rollout(scene, n_steps=400, save_every=20)
    nf = scene.scheme.n_fluid
    target = CentroidSeriesTarget("twin", np.asarray(out.frames.time), np.asarray(light_centroid(out.frames, nf)),
                                  nf, 20)
    res = jsph.calibrate(scene.with_params(surface_tension=12.0), {"surface_tension": (2.0, 200.0)}, target,
                         n_steps=400, iterations=12, learning_rate=0.3, progress=False, checkpoint_every=20)
    assert float(np.ravel(res.values["surface_tension"])[0]) == pytest.approx(24.5, rel=0.02)


def test_naive_single_phase_form_fails_where_the_multiphase_form_holds(outdir):
    """The stability map's key cell: TC1 (10:1) with the single-phase terms across the interface (delta-SPH
    diffusing the 10:1 density jump) stops on the blow-up check within 0.1 s; the multiphase form runs."""
    bad = jsph.make_scene("hysing_tc1", dx=0.05, formulation="single", t_end=0.1)
    s = run_quiet(bad, outdir, n_frames=2)
    assert s.stopped is not None
    good = jsph.make_scene("hysing_tc1", dx=0.05, t_end=0.1)
    assert run_quiet(good, outdir, n_frames=2).stopped is None


def test_unknown_pair_volumes_are_refused_by_name():
    """A misspelt ``volumes`` is a one-line error naming the parameter and its values, from the pair function
    (static: before any tracing), the term and the scene, never a silent fallback to one of the forms."""
    from jsph.physics.multiphase import MultiphasePressure, pair_volumes

    with pytest.raises(ValueError, match=r"volumes: must be one of squares, product, got 'prod'"):
        pair_volumes(1.0, 2.0, "prod")
    with pytest.raises(ValueError, match="volumes: must be one of"):
        MultiphasePressure(volumes="prod")
    with pytest.raises(ValueError, match="volumes"):
        jsph.make_scene("hysing_tc1", volumes="prod")


def test_background_pressure_default_is_rho_g_h_at_1000_to_1_and_a_tenth_of_it_at_10_to_1():
    """The documented defaults (docs/multiphase.md, Test case 2): rho_liquid g H for the 1000:1 scenes (hysing_tc2
    reached t = 3 at r0/dx = 10 only with it; 0.1 / 0.5 rho g H stopped at t = 2.76 / 2.97), 0.1 rho g H for the
    10:1 ones (TC1: a larger level slows the rise, the absolute-pressure error), sigma / r0 without gravity;
    ``--set background=`` overrides it. hysing_tc1 (session 24), hysing_tc2 and bubble_2d (session 25) default to
    ``datum="bubble"``: the liquid's pressure is zero at the bubble's starting height (0.5), i.e. a background of
    -rho g (H - 0.5) (plus a given background); ``datum=top`` restores 0.1 / 1 rho g H."""
    rho_g_h = 1000.0 * 0.98 * 2.0
    for name, frac, opts in (("hysing_tc2", 1.0, {"datum": "top"}), ("bubble_2d", 1.0, {"datum": "top"}),
                             ("hysing_tc1", 0.1, {"datum": "top"})):
        scene = jsph.make_scene(name, dx=0.05, **opts)
        np.testing.assert_allclose(np.asarray(scene.params.background_pressure), frac * rho_g_h, rtol=1e-6)
    for name, given, expected in (("hysing_tc1", None, 0.0), ("hysing_tc1", 100.0, 100.0), ("hysing_tc2", None, 0.0),
                                  ("bubble_2d", None, 0.0)):
        opts = {} if given is None else {"background": given}
        scene = jsph.make_scene(name, dx=0.05, **opts)
        np.testing.assert_allclose(np.asarray(scene.params.background_pressure), expected - 1000.0 * 0.98 * 1.5,
                                   rtol=1e-6)
    np.testing.assert_allclose(np.asarray(jsph.make_scene("droplet_2d", dx=0.05).params.background_pressure), 4.0,
                               rtol=1e-6)
    given = jsph.make_scene("hysing_tc2", dx=0.05, background=196.0, datum="top").params.background_pressure
    np.testing.assert_allclose(np.asarray(given), 196.0, rtol=1e-6)


def test_shift_scale_is_the_liquids_in_every_phase():
    """The delta+-SPH shift's scale Ma c0 (2h)^2 / h is U_ref 4 h (physics/shifting.py): c0 is the first
    material's for every particle. A light phase given the liquid's Tait stiffness has 14x the liquid's sound
    speed at 1000:1; with its own c0 it was shifted 14x more (hysing_tc2 blew up at t = 2.6 at r0/dx = 10)."""
    from types import SimpleNamespace

    from jsph.physics import ParticleShifting
    from jsph.physics.ale import ShiftingVelocity

    params = jsph.make_scene("hysing_tc2", dx=0.05).params
    c = np.asarray(params.c0)
    assert c[1] > 10 * c[0]  # the case this guards: a much faster light phase
    h, dt = 0.0615, 1e-4
    for term, per_step in ((ParticleShifting(), dt), (ShiftingVelocity(), 1.0)):
        rows = [float(term.row_scale(SimpleNamespace(material=jnp.asarray(m), h=jnp.asarray(h)), params, dt))
                for m in (0, 1)]
        expected = -0.05 * c[0] * per_step * 4.0 * h  # Ma c0 (dt) (2h)^2 / h, Ma 0.05 the scene's
        np.testing.assert_allclose(rows, [expected, expected], rtol=1e-6)
