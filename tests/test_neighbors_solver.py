"""The solver gives the same answer with every exact neighbour search (to round-off).

A periodic Taylor-Green set (constant h: the classic linked list qualifies) and a short run:
one right-hand side and a few steps with ``--nnps`` = all_pairs, linked_list,
improved_linked_list and adt. The neighbour *order* inside a row differs between methods, so the
pair sums are added in a different order: the results agree to float64 round-off, not bitwise.
"""

from __future__ import annotations

import equinox as eqx
import numpy as np
import pytest

from conftest import evaluate

import jsph

METHODS = ["all_pairs", "linked_list", "improved_linked_list", "adt"]


@pytest.fixture(scope="module")
def runs():
    out = {}
    for method in METHODS:
        scene = jsph.make_scene("taylor_green", dx=1 / 16, dtype="float64", nnps=method, skin=0.0)
        p = scene.particles
        h = scene.scheme.smoothing_length(p, scene.params)
        nbrs = scene.search.allocate(p.position, h, max_neighbors=40)  # one K: one RHS compilation
        assert int(nbrs.overflow) == 0
        _, acc, _, _ = eqx.filter_jit(evaluate, )(scene.scheme, p, nbrs, scene.params, p.velocity)
        out[method] = np.asarray(acc)
    return out


@pytest.mark.parametrize("method", METHODS[1:])
def test_rhs_agrees_across_methods(runs, method):
    ref = runs["all_pairs"]
    err = np.abs(runs[method] - ref).max() / np.abs(ref).max()
    assert err < 1e-12, err


def test_nnps_auto_picks_adt_on_large_graded_models_and_lists_the_same_pairs():
    """``nnps=auto`` (the default): the ADT on a graded model of >= AUTO_ADT_MIN_PARTICLES particles (its
    cost is flat in the stretching ratio, the improved linked list's cells are sized by the coarsest h), the
    improved linked list on uniform and small graded models (it compiles faster: experiments/bench_graded.py);
    an explicit method wins, and the choice is recorded in the scene's options. Both searches are exact, so
    on a graded dam break they list the same neighbour set in every row (only the order inside a row may
    differ)."""
    from jsph.scenes._scene import AUTO_ADT_MIN_PARTICLES, auto_nnps

    assert auto_nnps(np.full(10**5, 0.01)) == "improved_linked_list"  # uniform, however large
    graded_spacing = np.repeat([0.01, 0.02], AUTO_ADT_MIN_PARTICLES // 2)
    assert auto_nnps(graded_spacing) == "adt"  # built by hand: spacings 2x apart
    assert auto_nnps(graded_spacing[:-1]) == "improved_linked_list"
    walls_apart = np.repeat([0.1, 0.08], AUTO_ADT_MIN_PARTICLES)  # uniform fluid, walls at their own spacing
    assert auto_nnps(walls_apart) == "improved_linked_list"
    assert auto_nnps(walls_apart, graded=1.5) == "adt"
    assert jsph.make_scene("dam_break_3d", dx=0.1).options["nnps"] == "improved_linked_list"  # 4,748: such walls
    uniform = jsph.make_scene("dam_break")
    small = jsph.make_scene("dam_break", graded=3)
    large = jsph.make_scene("dam_break", graded=3, dx=0.000714375)  # a/80: 4,383 particles
    forced = jsph.make_scene("dam_break", graded=3, nnps="adt")
    for scene, method, cls in [(uniform, "improved_linked_list", "ImprovedLinkedList"),
                               (small, "improved_linked_list", "ImprovedLinkedList"),
                               (large, "adt", "BalancedADT"), (forced, "adt", "BalancedADT")]:
        assert (scene.options["nnps"], type(scene.search).__name__) == (method, cls)
    p = small.particles
    h = small.scheme.smoothing_length(p, small.params)
    lists = [np.asarray(s.search.allocate(p.position, h, max_neighbors=40).idx) for s in (small, forced)]
    rows = [[frozenset(r[r < p.n].tolist()) for r in idx] for idx in lists]
    assert rows[0] == rows[1]
    assert min(len(r) for r in rows[0]) > 0
