"""Jitted vs op-by-op evaluation on > 20k particles (guard against jax-ml/jax#39103).

jax 0.10.2 silently miscompiles vmapped mat-vec + reduction on CPU above ~16k rows, which is the
SPH pair-sum pattern; ``pyproject.toml`` excludes that version. This test catches a recurrence
with any jax: one right-hand side (continuity, EOS, pressure, laminar viscosity, shifting) and
one full KDK step on a 22,500-particle periodic Taylor-Green set, compiled with ``jax.jit`` and
run eagerly under ``jax.disable_jit()``. A miscompiled reduction gives O(1) differences; the two
paths may only differ by float32 rounding (~1e-6 relative).

The scene runs the symmetric pressure form (``pressure="symmetric"``, plain viscosity), not the Taylor-Green
default's difference form: the test is about the compiled reductions, which are the same pair sums in both, and
the difference form sums differences of rounded pressures, so the EOS's rounding (jit vs eager 2.4e-5 of max|p|,
the fused power differs) reaches its accelerations amplified (6.2e-5 measured, over the bound measured for the
symmetric form). A miscompile would still be O(1).
"""

from __future__ import annotations

import dataclasses

import equinox as eqx
import jax
import numpy as np
import pytest
from conftest import evaluate, tol

import jsph
from jsph.integrator import kick_drift_kick
from jsph.scenes.taylor_green import PREVIOUS_DEFAULT


@pytest.fixture(scope="module")
def big_tgv():
    scene = jsph.make_scene("taylor_green", dx=1 / 150, dtype="float32", **PREVIOUS_DEFAULT)
    assert scene.particles.n > 20_000
    p = scene.particles
    # jitter the lattice by 0.1 dx: on a perfect lattice the shifting sum cancels to round-off noise
    rng = np.random.default_rng(0)
    x = scene.scheme.box.wrap(p.position + rng.uniform(-0.1, 0.1, p.position.shape).astype(np.float32) / 150)
    p = eqx.tree_at(lambda s: s.position, p, x)
    scene = dataclasses.replace(scene, particles=p)
    h = scene.scheme.smoothing_length(p, scene.params)
    nbrs = scene.search.allocate(p.position, h)
    return scene, nbrs


def _rel(a, b):
    a, b = np.asarray(a, np.float64), np.asarray(b, np.float64)
    return np.abs(a - b).max() / max(np.abs(b).max(), 1e-30)


def test_rhs_jit_equals_no_jit(big_tgv):
    scene, nbrs = big_tgv
    sch, prm, p = scene.scheme, scene.params, scene.particles

    def rhs(p, nbrs, prm):
        p2, acc, _, shift = evaluate(sch, p, nbrs, prm, p.velocity, jax.numpy.float32(scene.dt))
        return p2.density, p2.pressure, acc, shift

    jitted = eqx.filter_jit(rhs)(p, nbrs, prm)
    with jax.disable_jit():
        eager = rhs(p, nbrs, prm)
    t = tol("float32")["jit"]
    for name, a, b in zip(("density", "pressure", "acceleration", "shift"), jitted, eager):
        assert np.all(np.isfinite(np.asarray(a))), name
        print(f"jit vs no-jit RHS, 22.5k particles, {name}: {_rel(a, b):.1e}")
        assert _rel(a, b) < t, (name, _rel(a, b))
    # not a vacuous comparison: the acceleration is O(10) and varies across the box
    assert np.abs(np.asarray(jitted[2])).max() > 1.0


def test_step_jit_equals_no_jit(big_tgv):
    """One full KDK step (drift, Verlet-skin neighbour update, RHS, kick)."""
    scene, nbrs = big_tgv
    init, step = kick_drift_kick(scene.scheme, scene.search, scene.stepper)
    state = eqx.filter_jit(init)(scene.particles, nbrs, scene.params)
    s_jit, info_jit = eqx.filter_jit(step)(state, scene.params)
    with jax.disable_jit():
        s_eager, info_eager = step(state, scene.params)
    t = tol("float32")["jit"]
    # positions: one step moves a particle by dt |v| ~ 2e-4, so only float32 rounding of x (~6e-8)
    # can differ; the sensitive checks are the velocity (dt a) and the density/pressure updates
    dx_max = float(
        np.abs(np.asarray(s_jit.particles.position) - np.asarray(s_eager.particles.position)).max()
    )
    print(f"jit vs no-jit step, position: max |dx| = {dx_max:.1e}")
    assert dx_max < 8 * tol("float32")["eps"]
    for name in ("velocity", "density", "pressure"):
        a, b = getattr(s_jit.particles, name), getattr(s_eager.particles, name)
        print(f"jit vs no-jit step, {name}: {_rel(a, b):.1e}")
        assert _rel(a, b) < t, (name, _rel(a, b))
    np.testing.assert_array_equal(np.asarray(s_jit.nbrs.idx), np.asarray(s_eager.nbrs.idx))
    assert float(info_jit.kinetic_energy) == pytest.approx(float(info_eager.kinetic_energy), rel=t)
