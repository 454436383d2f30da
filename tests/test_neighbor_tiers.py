"""The two-tier neighbour list (``jsph/neighbors/_tiers.py``): the same pairs, the same physics, fewer slots.

References: the one-tier list of the same search (itself checked against scipy in test_neighbors.py) for
the neighbour sets, and the one-tier right-hand side and gradient for the solver. The pair sums of a tail
row are added in a different order (first tier, then tail), so float64 results agree to round-off, not
bitwise: 1e-12 relative is ~1e4 ulps of sums of ~40 terms, far below any physical difference (a missing
neighbour changes the density by ~1e-2).
"""

from __future__ import annotations

import dataclasses

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest

from conftest import evaluate

import jsph
from jsph.neighbors import OVERFLOW_NEIGHBORS, make_search
from jsph.neighbors._list import OVERFLOW_TAIL
from jsph.neighbors._tiers import M_FLOOR, plan_tiers
from jsph.space import Box


def _graded_points(coarse=0.1, n=2000, seed=0, h_coarse=0.075):
    """Random points, a fraction ``coarse`` of them with a 3x larger h: those rows list ~4x the neighbours
    (~16 fine, ~63 coarse), the typical count sits in the first tier and the coarse rows in the tail."""
    rng = np.random.default_rng(seed)
    x = rng.uniform(0, 1, (n, 2))
    h = np.where(np.random.default_rng(seed + 1).uniform(size=n) < coarse, h_coarse, 0.025)
    return x, h


def _sets(nbrs):
    d = np.asarray(nbrs.dense())
    n = d.shape[0]
    return [frozenset(r[r < n].tolist()) for r in d]


def test_plan_tiers_rule():
    """K1 = ceil(1.2 x the 90th percentile), M >= N/5 rounded to 8, one tier where the saving is < 10 %."""
    counts = np.full(1000, 20)
    counts[:50] = 60  # 5 % of rows with three times the neighbours
    k1, m, k2 = plan_tiers(counts, 90, 2)
    assert (k1, k2) == (24, 66)
    assert m >= M_FLOOR * 1000 and m % 8 == 0 and m >= 1.5 * 50
    assert plan_tiers(counts, 90, 1) == (90, 0, 0)
    assert plan_tiers(np.full(1000, 20), 25, 2) == (25, 0, 0)  # K1 = 24 of 25: nothing to save
    assert plan_tiers(np.zeros(0, int), 4, 2) == (4, 0, 0)
    with pytest.raises(ValueError, match="tiers: must be 1 or 2"):
        plan_tiers(counts, 90, 3)


@pytest.mark.parametrize("method", ["all_pairs", "improved_linked_list", "adt"])
def test_two_tiers_list_the_same_pairs_as_one(method):
    x, h = _graded_points()
    search = make_search(method, Box([0.0, 0.0], [1.0, 1.0]), skin=0.002)
    one = search.allocate(x, h)
    two = search.allocate(x, h, tiers=2)
    k1, m, k2 = two.tiers
    assert one.tiers == (one.max_neighbors, 0, 0) and m > 0 and k1 + k2 == one.max_neighbors
    assert two.slots < 0.5 * one.slots  # the point of it (measured 0.38 here)
    assert np.sum(np.asarray(two.tail_row) < len(x)) > 0.05 * len(x)  # the coarse rows are in the tail
    assert int(two.overflow) == 0
    assert _sets(one) == _sets(two)
    assert np.array_equal(np.asarray(one.counts()), np.asarray(two.counts()))
    rows = np.asarray(two.tail_row)
    assert np.all(np.diff(rows[rows < len(x)]) > 0)  # ascending particle ids, pad N after them
    # the jitted rebuild keeps the tiers and lists the pairs of a fresh allocation
    moved = x + 1e-3 * np.sin(7 * x[:, ::-1])
    rebuilt = jax.jit(search.build)(jnp.asarray(moved), jnp.asarray(h), two)
    assert rebuilt.tiers == two.tiers and int(rebuilt.overflow) == 0
    assert _sets(rebuilt) == _sets(search.allocate(moved, h))


def test_tail_overflow_is_flagged_and_reallocation_grows_it():
    """More rows above K1 than the tail has: OVERFLOW_TAIL (never a silently truncated list); the host's
    reallocation grows M until they fit, and the pairs are all there."""
    x, h = _graded_points()
    search = make_search("improved_linked_list", Box([0.0, 0.0], [1.0, 1.0]))
    two = search.allocate(x, h, tiers=2)
    k1, m, k2 = two.tiers
    _, h_big = _graded_points(coarse=0.35)  # 35 % coarse rows: more than the tail's M >= N/5
    crowded = jax.jit(search.build)(jnp.asarray(x), jnp.asarray(h_big), two)
    code = int(crowded.overflow)
    assert code & OVERFLOW_TAIL
    grown = search.reallocate(x, h_big, crowded)
    assert int(grown.overflow) == 0 and grown.tiers[1] > m
    assert _sets(grown) == _sets(search.allocate(x, h_big))
    # a row over K1 + K2 is still the one-tier flag, and the width grows 1.6 x (only the tail pays)
    _, h_huge = _graded_points(coarse=0.35, h_coarse=0.15)
    full = jax.jit(search.build)(jnp.asarray(x), jnp.asarray(h_huge), grown)
    assert int(full.overflow) & OVERFLOW_NEIGHBORS
    wider = search.reallocate(x, h_huge, full)
    assert int(wider.overflow) == 0 and wider.max_neighbors >= 1.6 * grown.max_neighbors
    assert _sets(wider) == _sets(search.allocate(x, h_huge))


@pytest.fixture(scope="module")
def graded_dam_break():
    scene = jsph.make_scene("dam_break", graded=3, dtype="float64", nnps="adt")
    p = scene.particles
    rng = np.random.default_rng(1)  # disordered, and 10 % of the rows (fluid and walls) with twice their h:
    f = scene.scheme.n_fluid       # rows of many counts, tail rows in both row blocks
    x = np.asarray(p.position).copy()
    x[:f] += 0.2 * np.asarray(p.spacing)[:f, None] * rng.uniform(-1, 1, (f, 2))
    h = np.asarray(scene.scheme.smoothing_length(p, scene.params))
    h = np.where(rng.uniform(size=h.shape) < 0.1, 2 * h, h)
    p = eqx.tree_at(lambda q: (q.position, q.velocity, q.h), p,
                    (jnp.asarray(x), jnp.asarray(rng.normal(0, 0.1, x.shape)), jnp.asarray(h)))
    return scene, p, p.h


def test_two_tier_rhs_equals_one_tier(graded_dam_break):
    """Every stage (density, walls, momentum, energy, shifting) sums both tiers: the same right-hand side."""
    scene, p, h = graded_dam_break
    one = scene.search.allocate(p.position, h, slack=1.5)
    two = scene.search.allocate(p.position, h, slack=1.5, tiers=2)
    assert two.tiers[1] > 0
    tail = np.asarray(two.tail_row)
    tail = tail[tail < p.n]
    f = scene.scheme.n_fluid
    assert np.any(tail < f) and np.any(tail >= f)  # tail rows in both row blocks
    outs = [eqx.filter_jit(evaluate)(scene.scheme, p, nb, scene.params, p.velocity, 1e-5) for nb in (one, two)]
    for a, b, name in [(outs[0][0].density, outs[1][0].density, "density"),
                       (outs[0][0].pressure, outs[1][0].pressure, "pressure"),
                       (outs[0][1], outs[1][1], "acceleration"), (outs[0][2], outs[1][2], "energy rate")]:
        a, b = np.asarray(a), np.asarray(b)
        assert np.abs(a - b).max() <= 1e-12 * max(np.abs(a).max(), 1e-300), name


def test_two_tier_gradient_equals_one_tier(graded_dam_break):
    """d(|acceleration|^2 of one RHS)/d(a scale of h) through both tiers: the scatter-add of the tail is
    differentiated like the row sums."""
    scene, p, h = graded_dam_break
    one = scene.search.allocate(p.position, h, slack=1.5)
    two = scene.search.allocate(p.position, h, slack=1.5, tiers=2)

    def loss(scale, nbrs):  # h scaled by 1 +- a little: inside the lists' skin-free support
        q = eqx.tree_at(lambda s: s.h, p, p.h * scale)
        _, acc, _, _ = evaluate(scene.scheme, q, nbrs, scene.params, p.velocity)
        return jnp.sum(acc * acc)

    g = [jax.jit(jax.grad(loss))(jnp.asarray(0.99), nb) for nb in (one, two)]
    assert np.isfinite(float(g[0])) and abs(float(g[0])) > 0
    assert abs(float(g[1]) - float(g[0])) <= 1e-10 * abs(float(g[0]))


def test_runs_use_two_tiers_and_match_one_tier():
    """The driver with two tiers on a graded dam break: the run lists fewer slots
    and ends where the one-tier run ends (float64, 300 steps)."""
    from jsph.driver.chunk import init_run, run_chunk

    ends = {}
    for tiers in (1, 2):  # 2 forced: the default "auto" takes one tier for a run this short
        scene = dataclasses.replace(jsph.make_scene("dam_break", graded=3, dtype="float64"), neighbor_tiers=tiers)
        state, _ = init_run(scene)
        for _ in range(3):
            state, _ = run_chunk(scene.scheme, scene.search, scene.stepper, tuple(scene.motions), state,
                                 scene.params, 100, jnp.asarray(1.0))
        assert int(state.nbrs.overflow) == 0
        ends[tiers] = state
    assert ends[1].nbrs.tiers[1] == 0 and ends[2].nbrs.tiers[1] > 0
    assert ends[2].nbrs.slots < 0.85 * ends[1].nbrs.slots
    a, b = ends[1].particles, ends[2].particles
    scale = np.abs(np.asarray(a.velocity)).max()
    assert np.abs(np.asarray(a.velocity) - np.asarray(b.velocity)).max() <= 1e-9 * scale
    assert np.abs(np.asarray(a.position) - np.asarray(b.position)).max() <= 1e-12


def test_bad_neighbor_tiers_is_one_clear_error():
    scene = jsph.make_scene("taylor_green", dx=1 / 10)
    with pytest.raises(ValueError, match=r"neighbor_tiers: must be 1 or 2, got 3"):
        jsph.make_rollout(scene, 2, neighbor_tiers=3)
    from jsph.driver.chunk import init_run

    with pytest.raises(ValueError, match=r"neighbor_tiers: must be 1, 2 or 'auto', got 0"):
        init_run(dataclasses.replace(scene, neighbor_tiers=0))


def test_driver_takes_two_tiers_for_long_runs_only():
    """``neighbor_tiers="auto"`` (the scenes' default): one tier for short runs (compile-bound: the second tier's
    programs compile ~3 s longer), two from TIERS_MIN_PARTICLE_STEPS particle-steps on."""
    from jsph.driver.chunk import TIERS_MIN_PARTICLE_STEPS, resolve_tiers

    scene = jsph.make_scene("dam_break")
    assert scene.neighbor_tiers == "auto"
    n, dt = scene.particles.n, scene.dt
    assert resolve_tiers(scene) == 1  # 2,093 particles x ~4,000 steps
    assert resolve_tiers(scene, t_end=1.01 * TIERS_MIN_PARTICLE_STEPS / n * dt) == 2
    assert resolve_tiers(dataclasses.replace(scene, neighbor_tiers=2)) == 2
    assert resolve_tiers(jsph.make_scene("dam_break", dx=0.000714375)) == 2  # a/80: 15,458 x 12,715
