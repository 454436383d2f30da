"""Gradients through rollouts (float64): central finite differences, finite gradients at padded
neighbour slots, isolated and coincident particles, checkpointing, and no retracing.

Each test compiles what it needs (pytest-xdist may run the tests of this module on different workers)."""

import math

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest

import jsph
from jsph.run.rollout import make_rollout

#: relative error of AD against central differences, per dtype (the issue's target for float64)
FD_RTOL = {jnp.float64: 1e-5}
N_STEPS = 12
#: the test rollouts are tiny: compile with XLA's optimisation off (about 3x faster to compile)
FAST_COMPILE = {"xla_backend_optimization_level": 0}

#: scene -> (options, {parameter: relative central-difference step}, velocity scale U). The small Verlet skin
#: makes the neighbour list rebuild inside the differentiated window (asserted), so the FD check covers
#: steps whose list changed. "velocity" is
#: the initial fluid velocity along a random direction field of size U. Each step lies inside the
#: plateau of a step scan (docs/gradients.md): larger steps straddle the kinks of Monaghan's
#: viscosity switch (v_ij . x_ij = 0), smaller ones drown in the round-off of the pressure sums.
CASES = {
    "taylor_green": ({"dx": 1 / 16, "alpha": 0.05, "skin": 0.05}, {"h_ratio": 1e-6, "alpha": 1e-4, "velocity": 1e-6},
                     1.0),
    "hydrostatic": ({"dx": 1 / 12, "skin": 0.02}, {"h_ratio": 1e-6, "alpha": 1e-4, "velocity": 1e-7}, math.sqrt(9.81)),
    "poiseuille": ({"dx": 1e-3 / 8, "skin": 0.0}, {"h_ratio": 1e-4, "viscosity": 1e-4, "velocity": 1e-6}, 2.5e-5),
}


class Case:
    """A scene with its rollout, a smooth functional of the final state and its jitted gradient."""

    def __init__(self, name, with_value_and_grad=True):
        opts, self.fd_params, self.u_scale = CASES[name]
        self.scene = jsph.make_scene(name, dtype="float64", **opts)
        s = self.scene
        self.fn = make_rollout(s, N_STEPS)
        nf = s.scheme.n_fluid
        rng = np.random.default_rng(0)
        p0 = s.particles
        self.weights = [jnp.asarray(rng.normal(size=a.shape)) for a in
                        (p0.position[:nf], p0.velocity[:nf], p0.density[:nf])]
        self.dx = float(s.options["dx"])
        self.rho0 = float(s.params.rho0[0])
        # A generic start: the lattice states of the scenes are symmetric, so many pairs have exactly
        # v_ij . x_ij = 0, where Monaghan's viscosity (a max(0, -mu_ij) switch) has a kink and central
        # differences straddle it. Jitter (1 % dx in position, 2 % U in velocity) moves the state off them.
        x = np.asarray(p0.position).copy()
        v = np.asarray(p0.velocity).copy()
        x[:nf] += 0.01 * self.dx * rng.uniform(-1, 1, size=x[:nf].shape)
        v[:nf] += 0.02 * self.u_scale * rng.normal(size=v[:nf].shape)
        self.p_test = eqx.tree_at(lambda p: (p.position, p.velocity), p0, (jnp.asarray(x), jnp.asarray(v)))
        # one compilation per scene: value, gradient and the rollout itself (aux)
        self.value_and_grad = value_and_grad(self.fn, self) if with_value_and_grad else None

    def loss(self, params, particles):
        return float(self.value_and_grad(params, particles)[0][0])

    def grad(self, params, particles):
        return self.value_and_grad(params, particles)[1]


def value_and_grad(fn, c):
    def f(params, particles):
        out = fn(params, particles)
        return final_state_functional(c, out), out

    return jax.jit(jax.value_and_grad(f, argnums=(0, 1), has_aux=True, allow_int=True),
                   compiler_options=FAST_COMPILE)


def final_state_functional(c: Case, out):
    """sum_i a_i.(x_i - x0_i)/dx + b_i.v_i/U + 1e3 c_i (rho_i - rho0_i)/rho0 over the fluid, random a, b, c."""
    nf, p0 = c.scene.scheme.n_fluid, c.scene.particles
    a, b, w = c.weights
    fr = out.final
    return (jnp.sum(a * (fr.position[:nf] - p0.position[:nf])) / c.dx + jnp.sum(b * fr.velocity[:nf]) / c.u_scale
            + jnp.sum(w * (fr.density[:nf] - p0.density[:nf])) / c.rho0 * 1e3)


_CASES = {}


def case(name) -> Case:
    if name not in _CASES:
        _CASES[name] = Case(name)
    return _CASES[name]


def _shift(params, name, delta):
    leaf = getattr(params, name)
    return eqx.tree_at(lambda p: getattr(p, name), params, leaf + delta)


@pytest.mark.parametrize("name", list(CASES))
def test_gradients_match_central_differences_and_are_finite(name):
    c = case(name)
    s = c.scene
    params, p0 = s.params, c.p_test
    g_params, g_particles = c.grad(params, p0)
    errors = {}
    for pname, rel in c.fd_params.items():
        if pname == "velocity":
            continue
        step = rel * float(np.max(np.abs(np.asarray(getattr(params, pname)))))
        fd = ((c.loss(_shift(params, pname, step), p0)) - (c.loss(_shift(params, pname, -step), p0))) / (
            2 * step)
        ad = float(jnp.sum(getattr(g_params, pname)))
        errors[pname] = (ad, fd, abs(ad - fd) / abs(fd))
    # initial velocity: directional derivative along a random field on the fluid rows
    nf = s.scheme.n_fluid
    dv = np.zeros(p0.velocity.shape)
    dv[:nf] = np.random.default_rng(1).normal(size=(nf, s.scheme.dim))
    dv = jnp.asarray(dv) * c.u_scale
    step = c.fd_params["velocity"]
    plus = eqx.tree_at(lambda p: p.velocity, p0, p0.velocity + step * dv)
    minus = eqx.tree_at(lambda p: p.velocity, p0, p0.velocity - step * dv)
    fd = ((c.loss(params, plus)) - (c.loss(params, minus))) / (2 * step)
    ad = float(jnp.sum(g_particles.velocity * dv))
    errors["initial velocity"] = (ad, fd, abs(ad - fd) / abs(fd))
    print(f"\n{name}: " + "; ".join(f"{k}: AD {v[0]:.10g} FD {v[1]:.10g} rel {v[2]:.2e}" for k, v in errors.items()))
    (_, out), _ = c.value_and_grad(params, p0)
    assert int(np.sum(np.asarray(out.info.rebuilt))) >= 1, "no neighbour rebuild inside the differentiated window"
    for k, (ad, fd, rel) in errors.items():
        assert abs(fd) > 1e-8, f"{k}: derivative too small to test ({fd})"
        assert rel <= FD_RTOL[jnp.float64], f"{name} d/d{k}: AD {ad} vs FD {fd} (rel {rel:.2e})"
    _check_finite_gradients_degenerate(c)


def _check_finite_gradients_degenerate(c: Case):
    """Padded neighbour slots in every row, two coincident fluid particles (r_ij = 0) and, where the box
    has empty space, an isolated fluid particle (all slots padded): every gradient is finite."""
    s = c.scene
    p0 = s.particles
    x = np.asarray(p0.position).copy()
    x[1] = x[0]  # coincident pair
    if s.scheme.n_wall:  # walled scenes have empty space in the box: put particle 2 far from everything
        lo, hi = np.array(s.scheme.box.lo), np.array(s.scheme.box.hi)
        x[2] = lo + 0.95 * (hi - lo)
    p = eqx.tree_at(lambda q: q.position, p0, jnp.asarray(x))
    (_, out), (g_params, g_particles) = c.value_and_grad(s.params, p)
    assert int(out.overflow) == 0 and int(out.bad) == 0
    counts = np.sum(np.asarray(c.fn.nbrs.mask), axis=1)
    assert counts.max() < c.fn.nbrs.max_neighbors  # every row has padded slots
    for leaf in jax.tree_util.tree_leaves((g_params, g_particles)):
        if jnp.issubdtype(leaf.dtype, jnp.floating):
            assert bool(jnp.all(jnp.isfinite(leaf)))
    assert np.all(np.isfinite(np.asarray(out.final.position)))


def _floating(tree):
    return [a for a in jax.tree_util.tree_leaves(tree) if jnp.issubdtype(a.dtype, jnp.floating)]


def test_nested_checkpointed_gradients_equal_plain():
    """Recursive checkpointing (segments of 2 steps grouped by 3, every step rematerialised, frames
    every 6 steps) gives the plain scan's gradients and the right frames."""
    c = Case("taylor_green", with_value_and_grad=False)  # self-contained (pytest-xdist may split the module)
    s = c.scene
    plain = make_rollout(s, N_STEPS, checkpoint_every=None, nbrs=c.fn.nbrs)
    assert (plain.checkpoint, plain.remat_step) == ((), False)
    (_, ref), g_ref = value_and_grad(plain, c)(s.params, s.particles)
    fn = make_rollout(s, N_STEPS, checkpoint_every=(2, 3), remat_step=True, save_every=6)
    (_, out), g = value_and_grad(fn, c)(s.params, s.particles)
    for a, b in zip(_floating(g_ref), _floating(g)):
        np.testing.assert_allclose(np.asarray(b), np.asarray(a), rtol=1e-9, atol=1e-12)
    assert out.frames.position.shape[0] == N_STEPS // 6 + 1
    np.testing.assert_array_equal(np.asarray(out.frames.position[0]), np.asarray(s.particles.position))
    np.testing.assert_allclose(np.asarray(out.frames.velocity[-1]), np.asarray(ref.final.velocity), rtol=1e-12,
                               atol=1e-14)
    # frames after 0, 6, 12 steps: at the times the per-step info reaches then (adaptive dt)
    t_info = np.concatenate([[0.0], np.asarray(ref.info.time)])
    np.testing.assert_allclose(np.asarray(out.frames.time), t_info[[0, 6, 12]], rtol=1e-12)
    np.testing.assert_allclose(np.asarray(out.info.kinetic_energy), np.asarray(ref.info.kinetic_energy), rtol=1e-12)


def test_auto_schedule_is_the_default_and_changes_nothing_but_memory():
    """``checkpoint_every="auto"`` (the default): segments of ~sqrt(n) steps dividing n, every step
    rematerialised, two levels past ONE_LEVEL_MAX; the forward is bit-identical to the plain scan (the same
    steps, only nested) and the gradient equal to round-off (float64: the recomputed steps are the same
    operations), while XLA's plan for the gradient's buffers shrinks (residuals of one step instead of n)."""
    from jsph.run.core import ONE_LEVEL_MAX, auto_schedule

    assert auto_schedule(1000) == ((25,), True)  # divisors of 1000 nearest sqrt(1000) = 31.6: 25 (40 is farther)
    assert auto_schedule(64) == ((8,), True)
    assert auto_schedule(5) == ((), True)  # short: remat alone
    assert auto_schedule(997) == ((), True)  # a prime: no segment divides it
    assert auto_schedule(100, save_every=20) == ((4,), True)  # segments nest inside the frame span
    ks, remat = auto_schedule(10 * ONE_LEVEL_MAX)
    assert len(ks) == 2 and remat and (10 * ONE_LEVEL_MAX) % (ks[0] * ks[1]) == 0
    c = Case("taylor_green", with_value_and_grad=False)
    s, n = c.scene, 48
    auto = make_rollout(s, n, nbrs=c.fn.nbrs)
    plain = make_rollout(s, n, checkpoint_every=None, nbrs=c.fn.nbrs)
    assert (auto.checkpoint, auto.remat_step) == ((6,), True)
    (_, out_a), g_a = value_and_grad(auto, c)(s.params, s.particles)
    (_, out_p), g_p = value_and_grad(plain, c)(s.params, s.particles)
    np.testing.assert_array_equal(np.asarray(out_a.final.position), np.asarray(out_p.final.position))
    np.testing.assert_array_equal(np.asarray(out_a.info.time), np.asarray(out_p.info.time))
    for a, b in zip(_floating(g_p), _floating(g_a)):
        np.testing.assert_allclose(np.asarray(b), np.asarray(a), rtol=1e-9, atol=1e-12)

    def temp_bytes(fn):
        loss = lambda params: final_state_functional(c, fn(params, s.particles))  # noqa: E731
        return jax.jit(jax.grad(loss)).lower(s.params).compile().memory_analysis().temp_size_in_bytes

    assert temp_bytes(auto) < 0.5 * temp_bytes(plain)


def test_grad_of_200_step_rollout_does_not_retrace():
    s = jsph.make_scene("taylor_green", dx=1 / 10, dtype="float64")
    fn = make_rollout(s, 200, checkpoint_every=20)

    def loss(params):
        return fn(params).info.kinetic_energy[-1]

    g = jax.jit(jax.grad(loss), compiler_options=FAST_COMPILE)
    g1 = g(s.params)
    assert g._cache_size() == 1
    g2 = g(s.with_params(h_ratio=1.3, c0=11.0).params)
    assert g._cache_size() == 1, "new parameter values must not retrace the rollout"
    for gi in (g1, g2):
        assert np.isfinite(float(gi.h_ratio)) and float(gi.h_ratio) != 0.0
    assert float(g1.h_ratio) != float(g2.h_ratio)


def test_float32_gradient_matches_central_differences():
    """The default dtype: d/d h_ratio of the final-state functional of a 12-step Taylor-Green rollout (adaptive
    dt) against central differences with a relative step of 1e-3. float32 round-off of the two losses is
    ~eps_32 |L| ~ 1e-7 |L|, divided by 2e-3 h_ratio; the truncation error is O(step^2) ~ 1e-6: the
    tolerance 2e-2 leaves room for |L| / |dL/dh| up to ~100 (measured ratio printed)."""
    s = jsph.make_scene("taylor_green", dx=1 / 16, dtype="float32", alpha=0.05, skin=0.05)
    fn = make_rollout(s, N_STEPS)
    rng = np.random.default_rng(0)
    nf = s.scheme.n_fluid
    wx = jnp.asarray(rng.normal(size=(nf, 2)), jnp.float32)

    def loss(params):
        return jnp.sum(wx * fn(params).final.velocity[:nf])

    g = jax.jit(jax.grad(loss), compiler_options=FAST_COMPILE)(s.params)
    f = jax.jit(loss, compiler_options=FAST_COMPILE)
    h = float(s.params.h_ratio)
    step = 1e-3 * h
    fd = (float(f(_shift(s.params, "h_ratio", step))) - float(f(_shift(s.params, "h_ratio", -step)))) / (2 * step)
    ad = float(g.h_ratio)
    print(f"float32 d/dh_ratio: AD {ad:.6g} FD {fd:.6g}, |L|/|dL| = {abs(float(f(s.params))) / abs(fd):.3g}")
    assert abs(fd) > 1e-3
    assert abs(ad - fd) <= 2e-2 * abs(fd)
