"""Two-level smoothing-length ratio h_ratio = (fine, coarse) on graded models: the field, the scene
option, gradients (central differences, float64) and a twin calibration that recovers both levels."""

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest

import jsph
from jsph.calibration import field_target
from jsph.physics.smoothing_length import h_ratio_field, smoothing_length

FAST_COMPILE = {"xla_backend_optimization_level": 0}
N_STEPS = 10


def test_field_is_log_linear_between_the_levels():
    sp = jnp.asarray([0.01, 0.02, 0.04, 0.08, 0.01], jnp.float64)  # 4 fluid + 1 wall
    r = np.asarray(h_ratio_field(jnp.asarray([1.2, 1.6]), sp, n_fluid=4))
    t = np.log(np.asarray(sp) / 0.01) / np.log(8.0)
    np.testing.assert_allclose(r, 1.2 + 0.4 * t, rtol=1e-14)
    assert float(h_ratio_field(jnp.asarray(1.3), sp, 4)) == 1.3
    uniform = jnp.full(5, 0.02)
    np.testing.assert_array_equal(np.asarray(h_ratio_field(jnp.asarray([1.2, 1.6]), uniform, 4)), 1.2)
    with pytest.raises(ValueError, match="h_ratio"):
        h_ratio_field(jnp.ones(3), sp, 4)


@pytest.mark.parametrize("mode", ["fixed", "constant", "adaptive"])
def test_equal_levels_equal_the_scalar_ratio(mode):
    rng = np.random.default_rng(1)
    sp = jnp.asarray(rng.uniform(0.01, 0.05, 50))
    m = 1000.0 * sp**2
    rho = jnp.asarray(1000.0 * (1 + 0.01 * rng.normal(size=50)))
    a = smoothing_length(mode, sp, m, rho, jnp.asarray(1.23), 40, 2)
    b = smoothing_length(mode, sp, m, rho, jnp.asarray([1.23, 1.23]), 40, 2)
    np.testing.assert_allclose(np.asarray(b), np.asarray(a), rtol=1e-15)


def test_scene_option_and_errors():
    sc = jsph.make_scene("hydrostatic", graded=3.0, h_ratio_coarse=1.5, quiet_start=False)
    nf = sc.scheme.n_fluid
    ratio = np.asarray(sc.particles.h / sc.particles.spacing)[:nf]
    sp = np.asarray(sc.particles.spacing)[:nf]
    assert sc.params.h_ratio.shape == (2,)
    np.testing.assert_allclose(ratio[sp == sp.min()], 1.23, rtol=1e-6)
    np.testing.assert_allclose(ratio[sp == sp.max()], 1.5, rtol=1e-6)
    order = np.argsort(sp)
    assert np.all(np.diff(ratio[order]) >= -1e-6)  # grows with the spacing
    with pytest.raises(ValueError, match="h_ratio_coarse.*graded"):
        jsph.make_scene("hydrostatic", h_ratio_coarse=1.5)
    with pytest.raises(ValueError, match="h_ratio_coarse"):
        jsph.make_scene("hydrostatic", graded=3.0, h_ratio_coarse=5.0)
    with pytest.raises(ValueError, match="alpha"):
        sc.with_params(alpha=(0.1, 0.2))


@pytest.fixture(scope="module")
def graded():
    """Graded hydrostatic tank (ratio 3), float64, two h levels, jittered start (off the kinks of
    Monaghan's viscosity switch, see tests/test_grad.py)."""
    sc = jsph.make_scene("hydrostatic", graded=3.0, dx=1 / 10, h_ratio_coarse=1.23, dtype="float64",
                          quiet_start=False)
    nf = sc.scheme.n_fluid
    rng = np.random.default_rng(0)
    p0 = sc.particles
    x = np.asarray(p0.position).copy()
    v = np.asarray(p0.velocity).copy()
    x[:nf] += 0.01 * np.asarray(p0.spacing)[:nf, None] * rng.uniform(-1, 1, size=x[:nf].shape)
    v[:nf] += 0.05 * rng.normal(size=v[:nf].shape)
    p = eqx.tree_at(lambda q: (q.position, q.velocity), p0, (jnp.asarray(x), jnp.asarray(v)))
    return sc, p, rng.normal(size=(nf, 2)), rng.normal(size=(nf, 2))


def test_gradient_wrt_both_levels_matches_central_differences(graded):
    sc, p, a, b = graded
    nf = sc.scheme.n_fluid
    fn = jsph.make_rollout(sc, N_STEPS, capacity_h_ratio=1.3, compiler_options=FAST_COMPILE)
    spacing = np.asarray(sc.particles.spacing)[:nf, None]

    def loss(ratio):
        params = eqx.tree_at(lambda q: q.h_ratio, sc.params, ratio)
        out = fn(params, p)
        fr = out.final
        return jnp.sum(a * (fr.position[:nf] - p.position[:nf]) / spacing) + jnp.sum(b * fr.velocity[:nf])

    r0 = jnp.asarray([1.23, 1.25])
    value_and_grad = jax.jit(jax.value_and_grad(loss))
    f0, g = value_and_grad(r0)
    assert np.all(np.isfinite(np.asarray(g)))
    eps = 1e-6
    for k in range(2):
        e = jnp.zeros(2).at[k].set(eps)
        fd = (float(value_and_grad(r0 + e)[0]) - float(value_and_grad(r0 - e)[0])) / (2 * eps)
        rel = abs(float(g[k]) - fd) / max(abs(fd), 1e-30)
        print(f"\nd/d h_ratio[{k}]: AD {float(g[k]):.10e} FD {fd:.10e} rel {rel:.2e}")
        assert rel < 1e-5, (k, float(g[k]), fd)
    # the two levels act on different particles: the gradients are not proportional to (1, 1)
    assert abs(float(g[0]) - float(g[1])) > 1e-3 * max(abs(float(g[0])), abs(float(g[1])))


def test_twin_calibration_recovers_both_levels(graded):
    """Target: final positions/velocities of a run with h_ratio = (1.30, 1.45); start at (1.23, 1.23)."""
    sc, p, _, _ = graded
    sc = dataclass_replace_particles(sc, p)
    truth_params = eqx.tree_at(lambda q: q.h_ratio, sc.params, jnp.asarray([1.30, 1.45]))
    truth = jsph.make_rollout(sc, N_STEPS, capacity_h_ratio=2.0, compiler_options=FAST_COMPILE)(truth_params)
    assert int(truth.overflow) == 0
    tgt = field_target(truth, sc, fields=("velocity", "position"))
    res = jsph.calibrate(sc, "h_ratio", tgt, n_steps=N_STEPS, iterations=30, learning_rate=0.1, progress=False,
                         compiler_options=FAST_COMPILE)
    print("\n" + "\n".join(res.lines()))
    got = np.asarray(res.values["h_ratio"])
    assert got.shape == (2,)
    np.testing.assert_allclose(got, [1.30, 1.45], atol=0.02)
    assert res.history[0]["loss"] > 100 * res.loss


def dataclass_replace_particles(scene, particles):
    import dataclasses

    return dataclasses.replace(scene, particles=particles)
