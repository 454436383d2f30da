"""The full viscous stress div(mu (grad v + grad v^T)) of the multiphase terms (``physics/viscous_stress.py``):
the velocity gradient, the transposed part's pair antisymmetry, a rigid rotation of two viscosities (no stress
at all: the exact answer is zero) and the scheme's stages."""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import jsph
from jsph.physics.viscous_stress import VELOCITY_GRADIENT, rotation_free_viscosity, transposed_viscous_stress


def _state(viscous_stress="full", mean="arithmetic", jitter=0.0, dx=0.02, **kw):
    """The periodic droplet box (r0 = 0.25 at the centre; mu 10 outside, 1 inside; one density), float64, its
    first neighbour lists; fluid positions jittered by ``jitter`` dx (one fixed random field)."""
    from jsph.driver.chunk import init_run

    opts = {"sigma": 0.0, "mu_liquid": 10.0, "mu_light": 1.0, "rho_light": 1000.0}
    opts.update(kw)
    scene = jsph.make_scene("droplet_2d", dx=dx, dtype="float64", time_step="fixed", viscous_stress=viscous_stress,
                            viscosity_mean=mean, **opts)
    nf = scene.scheme.n_fluid
    x = np.array(scene.particles.position)
    x[:nf] += jitter * dx * np.asarray(jax.random.uniform(jax.random.PRNGKey(1), (nf, 2), jnp.float64, -1.0, 1.0))
    scene = dataclasses.replace(scene, particles=dataclasses.replace(scene.particles, position=jnp.asarray(x)))
    state, _ = init_run(scene)
    return scene, state


def _viscous_acceleration(scene, state, v):
    """The fluid rows' acceleration from the velocity field ``v`` alone: rhs(v) - rhs(0) at the same density
    (the first right-hand side keeps it; pressure and gravity cancel, the viscous terms are linear in v)."""
    p = state.particles
    _, d1 = scene.scheme.rhs(p, state.nbrs, scene.params, v, None)
    _, d0 = scene.scheme.rhs(p, state.nbrs, scene.params, jnp.zeros_like(v), None)
    return np.asarray(d1.acceleration - d0.acceleration)


def _rotation(p, omega=1.0):
    r = p.position - jnp.array([0.5, 0.5])
    return jnp.stack([-r[:, 1], r[:, 0]], axis=1) * omega, np.linalg.norm(np.asarray(r), axis=1)


@pytest.mark.parametrize("jitter", [0.0, 0.1])
def test_rigid_rotation_of_two_viscosities_feels_no_viscous_force_with_the_full_stress(jitter):
    """v = omega x (x - c) has grad v + grad v^T = 0: no viscous force anywhere, whatever mu(x) (mu 10 outside
    the circle, 1 inside). The Laplacian form div(mu grad v) alone leaves (grad mu . grad) v, a torque on the
    interface of size ~ [mu] omega / (rho h) = 0.37 m/s^2 here (measured 0.37 / 0.45 max on the lattice /
    jittered, harmonic pair mean). The rotation-free form removes the pair's mean rotation from the velocity
    difference with the per-phase corrected gradient, which is exact for a linear field: zero to round-off
    (measured 0 in float64 inside r < 0.4, away from the box's periodic edge, where the rotation is not
    periodic), asserted 1e-9 of the scale. The two-pass full stress cancels the torque only
    with the arithmetic pair mean, whose jump the transposed part's (T_i + T_j) / 2 sees too: measured 0.6 % /
    1.3 % of the scale, asserted 3 %; the torque on the inner fluid 6 % of the Laplacian form's (0.017 vs
    0.29), asserted 10 %."""
    lap, state = _state("laplacian", "harmonic", jitter)
    nf = lap.scheme.n_fluid
    v, r = _rotation(state.particles)
    r = r[:nf]
    near = np.abs(r - 0.25) < 0.06
    scale = (10.0 - 1.0) * 1.0 / (1000.0 * float(state.particles.h[0]))
    x = np.asarray(state.particles.position[:nf]) - 0.5
    m = np.asarray(state.particles.mass[:nf])
    inner = r < 0.25

    def torque(a):
        return np.sum(m[inner] * (x[inner, 0] * a[inner, 1] - x[inner, 1] * a[inner, 0]))

    a_lap = _viscous_acceleration(lap, state, v)
    assert np.abs(a_lap[near]).max() > 0.5 * scale
    rf, _ = _state("rotation_free", "harmonic", jitter)
    a_rf = _viscous_acceleration(rf, state, v)
    inside = r < 0.4  # away from the box's periodic edge, where the rotation is not periodic
    assert np.abs(a_rf[inside]).max() < 1e-9 * scale, np.abs(a_rf[inside]).max() / scale
    full, _ = _state("full", "arithmetic", jitter)
    a_full = _viscous_acceleration(full, state, v)
    assert np.abs(a_full[near]).max() < 0.03 * scale, np.abs(a_full[near]).max() / scale
    assert abs(torque(a_full)) < 0.1 * abs(torque(a_lap))


def _layered_shear_error(viscous_stress, mean, dx):
    """Largest error of the viscous acceleration next to two flat interfaces (mu 1 for 0.25 <= y < 0.75, 10
    elsewhere, in the periodic droplet box with its materials reassigned) for u(y) = int sin(2 pi y) / mu dy:
    the shear stress mu u' = sin(2 pi y) is continuous, so the exact acceleration is smooth, 2 pi cos(2 pi y)
    / rho (the transposed part is zero for a layered flow); and its largest value."""
    from scipy.integrate import cumulative_trapezoid

    from jsph.driver.chunk import init_run

    scene = jsph.make_scene("droplet_2d", dx=dx, dtype="float64", time_step="fixed", sigma=0.0, mu_liquid=10.0,
                            mu_light=1.0, rho_light=1000.0, viscous_stress=viscous_stress, viscosity_mean=mean)
    nf = scene.scheme.n_fluid
    y = np.asarray(scene.particles.position[:, 1])
    mat = np.asarray(scene.particles.material).copy()
    mat[:nf] = ((y[:nf] >= 0.25) & (y[:nf] < 0.75)).astype(mat.dtype)
    scene = dataclasses.replace(scene, particles=dataclasses.replace(scene.particles, material=jnp.asarray(mat)))
    state, _ = init_run(scene)
    yy = np.linspace(0.0, 1.0, 20001)
    u = cumulative_trapezoid(np.sin(2 * np.pi * yy) / np.where((yy >= 0.25) & (yy < 0.75), 1.0, 10.0), yy, initial=0)
    uy = jnp.asarray(np.interp(y, yy, u))
    a = _viscous_acceleration(scene, state, jnp.stack([uy, jnp.zeros_like(uy)], axis=1))
    exact = 2 * np.pi * np.cos(2 * np.pi * y[:nf]) / 1000.0
    near = (np.abs(y[:nf] - 0.25) < 0.06) | (np.abs(y[:nf] - 0.75) < 0.06)
    return np.abs(a[near, 0] - exact[near]).max()


def test_layered_shear_across_a_viscosity_jump_converges_with_the_harmonic_rotation_free_form():
    """A layered shear flow with a continuous stress: the harmonic pair mean is the series conductance of the
    two layers, so the error next to the interface falls with dx (rotation-free form measured 0.075 -> 0.0067
    m/s^2 from dx = 0.02 to 0.01, the Laplacian form 0.037 -> 0.0033); the arithmetic mean overstates the
    coupling by (mu_1 + mu_2)^2 / (4 mu_1 mu_2) = 3 and its error stays ~0.2 (measured 0.205 / 0.195: O(1),
    30x the exact acceleration 2 pi / rho). Asserted: the rotation-free error falls by 3x or more, and is below
    half the arithmetic one at dx = 0.02."""
    coarse = _layered_shear_error("rotation_free", "harmonic", 0.02)
    fine = _layered_shear_error("rotation_free", "harmonic", 0.01)
    arithmetic = _layered_shear_error("full", "arithmetic", 0.02)
    assert fine < coarse / 3.0, (coarse, fine)
    assert coarse < 0.5 * arithmetic, (coarse, arithmetic)


def test_velocity_gradient_of_a_linear_field_is_exact_on_each_side_of_the_interface():
    """v = A x gives G_i[a, b] = d_a v_b = A[b, a]: the per-phase sums with the moment correction are exact for a
    linear field on any support, the interface's half supports and a jittered lattice included (away from the
    box's periodic edge, where x jumps); float64 round-off, asserted 1e-9 of |A|."""
    from jsph.scheme.context import Context, Derivatives

    scene, state = _state("rotation_free", jitter=0.2)
    a = jnp.array([[0.3, -1.2], [0.7, 0.1]])
    p = state.particles
    v = p.position @ a.T
    sch, lay = scene.scheme, scene.scheme.layout
    rows = sorted({r for st in sch.stages for r in st.geometry_rows()})
    ctx = Context(particles=p, v=v, v_visc=v, wall_acceleration=jnp.zeros((lay.n - lay.n_fluid, 2)), dt=None,
                  geometry={r: sch.geometry(p.position, p.h, state.nbrs, lay.rows(r)) for r in rows},
                  derivatives=Derivatives.zeros(lay.n_fluid, 2, v.dtype, lay.n_body))
    for stage in sch.stages:  # Scheme.rhs's loop, up to the stage that makes the gradient
        ctx = stage(sch, ctx, scene.params)
        if VELOCITY_GRADIENT in ctx.aux:
            break
    seen = {"g": ctx.aux[VELOCITY_GRADIENT]}
    nf = scene.scheme.n_fluid
    r = np.linalg.norm(np.asarray(p.position[:nf]) - 0.5, axis=1)
    g = np.asarray(seen["g"])[:nf][r < 0.4]
    np.testing.assert_allclose(g, np.broadcast_to(np.asarray(a).T, g.shape), atol=1e-9 * float(jnp.abs(a).max()))


def test_transposed_pair_is_antisymmetric_so_momentum_is_conserved():
    """m_i a_ij = -m_j a_ji for the transposed part and the rotation-free pair with random gradients and
    velocities, 1000:1 densities, different spacings and h (float64 round-off); and the whole jittered droplet
    box at 1000:1 with a random velocity field (periodic, no walls): sum_i m_i a_i = 0 to 1e-12 of
    sum_i m_i |a_i|."""
    from jsph.kernels import CubicSpline
    from jsph.physics.pairs import PairGeometry
    from jsph.physics.view import ParticleView

    rng = np.random.default_rng(3)
    k = CubicSpline()
    for mi, mj in [(0, 1), (1, 0), (0, 0)]:
        views = []
        for mat in (mi, mj):
            rho = (1000.0 if mat == 0 else 1.0) * rng.uniform(0.95, 1.05)
            dx = rng.uniform(0.01, 0.03)
            views.append(ParticleView(rho=jnp.float64(rho), p=jnp.float64(0.0), v=jnp.zeros(2), v_visc=jnp.zeros(2),
                                      m=jnp.float64(rho * dx**2), c=jnp.float64(10.0),
                                      mu=jnp.float64(10.0 if mat == 0 else 0.1), rho0=jnp.float64(rho),
                                      fluid=jnp.float64(1.0), material=jnp.int32(mat), h=jnp.float64(1.23 * dx),
                                      w_dx=jnp.float64(1.0), aux={VELOCITY_GRADIENT: jnp.asarray(rng.normal(size=(2, 2)))}))
        pi, pj = views
        xi, xj = rng.uniform(0, 0.01, 2), rng.uniform(0, 0.01, 2)

        def geom(a, b, ha, hb):
            d = jnp.asarray(a - b)
            r = jnp.linalg.norm(d)
            h = 0.5 * (ha + hb)
            return PairGeometry(j=jnp.int32(0), mask=jnp.bool_(True), dx=d, r=r, h=h, w=k.w(r, h, 2),
                                grad_w=k.grad_w(d, r, h, 2))

        pi = dataclasses.replace(pi, v_visc=jnp.asarray(rng.normal(size=2)))
        pj = dataclasses.replace(pj, v_visc=jnp.asarray(rng.normal(size=2)))
        for vol in ("product", "squares"):
            for f in (transposed_viscous_stress, rotation_free_viscosity):
                fij = pi.m * f(pi, pj, geom(xi, xj, pi.h, pj.h), volumes=vol)
                fji = pj.m * f(pj, pi, geom(xj, xi, pj.h, pi.h), volumes=vol)
                np.testing.assert_allclose(np.asarray(fij + fji) / float(jnp.abs(fij).max()), 0.0, atol=1e-12)

    for form, mean in (("full", "arithmetic"), ("rotation_free", "harmonic")):
        scene, state = _state(form, mean, jitter=0.2, rho_light=1.0)
        v = jnp.asarray(0.1 * rng.normal(size=state.particles.velocity.shape))
        a = _viscous_acceleration(scene, state, v)
        m = np.asarray(state.particles.mass)[: scene.scheme.n_fluid]
        total = np.sum(m[:, None] * a, axis=0)
        assert np.all(np.abs(total) < 1e-12 * np.sum(m * np.linalg.norm(a, axis=1))), (form, total)


def test_full_stress_adds_the_gradient_to_the_colour_stage_and_is_refused_by_name_otherwise():
    from jsph.scheme import default_multiphase_terms
    from jsph.scheme.stages import PairStage

    from jsph.scheme.multiphase import VelocityGradientCorrection

    for form, viscous in (("full", ["MultiphaseViscosity", "TransposedViscousStress"]),
                          ("rotation_free", ["RotationFreeViscosity"])):
        scene = jsph.make_scene("hysing_tc1", dx=0.05, viscous_stress=form)
        names = [s.name if isinstance(s, PairStage) else type(s).__name__ for s in scene.scheme.stages]
        stages = {s.name: [t.name for t in s.terms] for s in scene.scheme.stages if isinstance(s, PairStage)}
        assert stages["colour"] == ["ColourGradient", "PhaseVelocityGradientSums", "PhaseMoment"]
        assert names.index("VelocityGradientCorrection") == names.index("colour") + 1
        assert stages["forces"] == ["MultiphasePressure", *viscous, "ParticleShifting"]  # tc1: shifting 0.05
    plain = jsph.make_scene("droplet_2d", dx=0.05)  # the Laplacian form, no shift
    assert not any(isinstance(s, VelocityGradientCorrection) for s in plain.scheme.stages)
    assert [t.name for t in plain.scheme.stages[-2].terms] == ["MultiphasePressure", "MultiphaseViscosity"]
    with pytest.raises(ValueError, match="viscous_stress: must be one of laplacian, full, rotation_free"):
        default_multiphase_terms(viscous_stress="symmetric")
    with pytest.raises(Exception, match="viscous_stress"):
        jsph.make_scene("hysing_tc1", dx=0.05, viscous_stress="x")
