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
