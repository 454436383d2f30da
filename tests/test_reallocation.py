"""Reallocation in a run without a host-side search compile: the list records what its builds measured
(``NeighborList.need``) and ``reallocate_from_run`` sizes the new list from it (``jsph/neighbors/_base.py``).

References: exact neighbour counts from scipy's cKDTree (the same criterion r < kappa h_ij + skin), and the
list a fresh ``allocate`` builds for the same state (the pair sets must be equal, not merely close).
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest
from scipy.spatial import cKDTree

import jsph.neighbors._base as base
from jsph.neighbors import OVERFLOW_NEIGHBORS, make_search
from jsph.neighbors._list import OVERFLOW_STACK, OVERFLOW_TAIL
from jsph.space import Box

BOX = Box([0.0, 0.0], [1.0, 1.0])
SKIN = 0.002


def _points(coarse=0.1, n=2000, seed=0, h_coarse=0.075):
    """Random points, a fraction ``coarse`` with a 3x larger h (rows of ~4x the neighbours)."""
    rng = np.random.default_rng(seed)
    x = rng.uniform(0, 1, (n, 2))
    h = np.where(np.random.default_rng(seed + 1).uniform(size=n) < coarse, h_coarse, 0.025)
    return x, h


def _counts(x, h, kappa=2.0, skin=SKIN):
    """Exact neighbour counts (brute force through a k-d tree, pairs with r < kappa (h_i + h_j)/2 + skin)."""
    pairs = cKDTree(x).query_pairs(kappa * h.max() + skin, output_type="ndarray")
    i, j = pairs[:, 0], pairs[:, 1]
    keep = np.linalg.norm(x[i] - x[j], axis=1) < kappa * 0.5 * (h[i] + h[j]) + skin
    return np.bincount(i[keep], minlength=len(x)) + np.bincount(j[keep], minlength=len(x))


def _sets(nbrs):
    d = np.asarray(nbrs.dense())
    n = d.shape[0]
    return [frozenset(r[r < n].tolist()) for r in d]


@pytest.fixture
def no_host_search(monkeypatch):
    """Fail if the host runs (and so compiles) the search's stage 1 or stage 2."""
    def refuse(*a, **k):
        raise AssertionError("the host ran a search stage")

    monkeypatch.setattr(base, "_pairs_jit", refuse)
    monkeypatch.setattr(base, "_compact_jit", refuse)


@pytest.mark.parametrize("method", ["improved_linked_list", "adt"])
def test_builds_record_their_needs(method):
    """need = (max count, rows above K1, the method's own need) of the build, the largest over builds, and
    frozen from the first overflowing build on (later states come from a truncated list)."""
    x, h = _points()
    search = make_search(method, BOX, skin=SKIN)
    nb = search.allocate(x, h, tiers=2)
    k1, m, _ = nb.tiers
    counts = _counts(x, h)
    need = np.asarray(nb.need)
    assert need[0] == counts.max() and need[1] == np.sum(counts > k1) and m > 0
    build = jax.jit(search.build)
    _, h2 = _points(coarse=0.15)  # more coarse rows, more counts: the need grows with the build
    grown = build(jnp.asarray(x), jnp.asarray(h2), nb)
    c2 = _counts(x, h2)
    assert int(grown.overflow) == 0
    assert np.asarray(grown.need)[0] == max(c2.max(), counts.max())
    assert np.asarray(grown.need)[1] == max(np.sum(c2 > k1), np.sum(counts > k1))
    if method == "adt":
        assert 0 < np.asarray(grown.need)[2] <= grown.capacity[0]  # the widest frontier, within F
    back = build(jnp.asarray(x), jnp.asarray(h), grown)  # fewer neighbours again: the maximum stays
    assert np.array_equal(np.asarray(back.need), np.asarray(grown.need))
    _, h_crowd = _points(coarse=0.35)  # rows above K1 (and K) beyond the list's: the search exact, so the counts
    crowded = build(jnp.asarray(x), jnp.asarray(h_crowd), nb)
    c3 = _counts(x, h_crowd)
    assert int(crowded.overflow) & OVERFLOW_TAIL and not int(crowded.overflow) & ~(OVERFLOW_NEIGHBORS | OVERFLOW_TAIL)
    assert np.asarray(crowded.need)[0] == max(c3.max(), counts.max())
    assert np.asarray(crowded.need)[1] == np.sum(c3 > k1) > m
    _, h_huge = _points(coarse=0.35, h_coarse=0.15)
    full = build(jnp.asarray(x), jnp.asarray(h_huge), nb)
    code = int(full.overflow)
    assert code & OVERFLOW_NEIGHBORS
    frozen = build(jnp.asarray(x), jnp.asarray(np.full_like(h, 0.3)), full)  # would count ~all pairs
    assert np.array_equal(np.asarray(frozen.need), np.asarray(full.need))
    # h grew past the cell edge / the frontier: the search itself was truncated, its counts a lower bound
    assert code & ~(OVERFLOW_NEIGHBORS | OVERFLOW_TAIL)
    assert counts.max() < np.asarray(full.need)[0] <= _counts(x, h_huge).max()


@pytest.mark.parametrize("method", ["improved_linked_list", "adt"])
def test_reallocate_from_run_sizes_from_the_needs_without_a_host_search(method, no_host_search):
    """A list overflowed by a run's build: the new K covers the measured count with the growth factor, the
    tail's M the measured rows, and the returned list is stale (empty, rebuilt by the first update) with the
    pairs of a fresh allocation after that update."""
    x, h = _points()
    search = make_search(method, BOX, skin=SKIN)
    nb = _allocate(search, x, h)
    _, h_huge = _points(coarse=0.35, h_coarse=0.15)
    full = jax.jit(search.build)(jnp.asarray(x), jnp.asarray(h_huge), nb)
    code = int(full.overflow)
    assert code & OVERFLOW_NEIGHBORS and code & OVERFLOW_TAIL
    c_max, rows_over, _ = (int(v) for v in np.asarray(full.need))
    new = search.reallocate_from_run(x, h_huge, full)  # the rerun's start state
    assert new.max_neighbors >= 1.6 * c_max  # the two-tier growth (only the tail pays)
    assert new.tiers[1] >= min(len(x), 1.5 * rows_over)
    assert int(new.overflow) == 0 and np.all(np.asarray(new.idx) == len(x))  # empty
    assert bool(search.needs_rebuild(jnp.asarray(x), jnp.asarray(h), new))  # stale: the next update builds
    rebuilt = jax.jit(search.update)(jnp.asarray(x), jnp.asarray(h_huge), new)
    assert int(rebuilt.overflow) == 0
    assert int(rebuilt.n_builds) == int(full.n_builds) + 1
    assert _sets(rebuilt) == _sets(_allocate_unpatched(search, x, h_huge))


def test_reallocate_from_run_grows_near_full_capacities_too(no_host_search):
    """An ADT frontier overflow with the counts at >= 80 % of K: K grows in the same reallocation (one
    recompile, not two in a row); the frontier to >= 1.5 x the measured width."""
    x, h = _points()
    search = make_search("adt", BOX, skin=SKIN)
    nb = _allocate(search, x, h)
    k = nb.max_neighbors
    near = int(np.floor(base.NEAR_FULL * k)) + 1  # counts above 80 % of K, within K: no count overflow
    assert near <= k
    stack = eqx.tree_at(lambda n: (n.overflow, n.need), nb,
                        (jnp.int32(OVERFLOW_STACK), jnp.asarray([near, 0, 40], jnp.int32)))
    new = search.reallocate_from_run(x, h, stack)
    assert new.max_neighbors > k
    assert new.capacity[0] >= 60  # 1.5 x 40 (the tree's 2^6 leaves allow 64)


_ORIG_PAIRS, _ORIG_COMPACT = base._pairs_jit, base._compact_jit


def _allocate(search, x, h):
    """``allocate`` with the real host stages, also under ``no_host_search``."""
    return _allocate_unpatched(search, x, h, tiers=2)


def _allocate_unpatched(search, x, h, tiers=1):
    saved = base._pairs_jit, base._compact_jit
    base._pairs_jit, base._compact_jit = _ORIG_PAIRS, _ORIG_COMPACT
    try:
        return search.allocate(x, h, tiers=tiers)
    finally:
        base._pairs_jit, base._compact_jit = saved


@pytest.mark.parametrize("method", ["all_pairs", "improved_linked_list", "adt"])
def test_allocate_unbuilt_has_the_capacities_and_rebuilds_to_the_same_list(method):
    """``allocate(built=False)`` (the run's start: the start state rebuilds at once): the capacities, tiers
    and needs of the built allocation, no entries; its first build is the built allocation's list."""
    x, h = _points()
    search = make_search(method, BOX, skin=SKIN)
    built = search.allocate(x, h, tiers=2)
    stale = search.allocate(x, h, tiers=2, built=False)
    assert stale.capacity == built.capacity and stale.tiers == built.tiers
    assert np.array_equal(np.asarray(stale.need), np.asarray(built.need))
    assert int(stale.overflow) == 0 and np.all(np.asarray(stale.idx) == len(x))
    rebuilt = jax.jit(search.build)(jnp.asarray(x), jnp.asarray(h), stale)
    assert np.array_equal(np.asarray(rebuilt.idx), np.asarray(built.idx))
    assert np.array_equal(np.asarray(rebuilt.tail_idx), np.asarray(built.tail_idx))
    tiny = search.allocate(x, h, max_neighbors=3, built=False)  # a K too small is flagged, as when built
    assert int(tiny.overflow) & OVERFLOW_NEIGHBORS


# ---- host-side counts for the run's start (``jsph/neighbors/_host_counts.py``) ---------------------------

@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("periodic", [False, True])
@pytest.mark.parametrize("f32", [True, False])
def test_host_counts_equal_the_device_build(dim, periodic, f32):
    """One h: the cKDTree radius counts are the device build's counts exactly (random points: no pair within
    round-off of the cut-off), periodic axes by minimum image (one axis periodic, the others walls)."""
    rng = np.random.default_rng(dim + 2 * periodic)
    box = Box([0.0] * dim, [1.0] * dim, periodic=[periodic] + [False] * (dim - 1))
    n = 1500 if dim == 2 else 2500
    x = rng.uniform(0, 1, (n, dim)).astype(np.float32 if f32 else np.float64)
    h = np.full(n, 0.03 if dim == 2 else 0.06, x.dtype)
    search = make_search("improved_linked_list", box, skin=SKIN)
    host = search._host_counts(x, h)
    device = np.asarray(search.allocate(x, h).counts())
    assert host is not None and host.dtype == np.int32
    assert np.array_equal(host, device)


def test_host_counts_never_below_the_device_at_ties_and_none_for_variable_h():
    """A lattice whose cut-off is exactly a lattice distance (the device's strict < drops those pairs): the host
    counts them (its radius is 1e-6 longer), never fewer; variable h and the ADT leave counting to the device."""
    dx = 0.25
    g = np.arange(8) * dx
    x = np.stack(np.meshgrid(g, g, indexing="ij"), -1).reshape(-1, 2)
    h = np.full(len(x), dx)  # kappa h = 2 dx exactly
    search = make_search("improved_linked_list", Box([0.0, 0.0], [2.0, 2.0]))
    host, device = search._host_counts(x, h), np.asarray(search.allocate(x, h).counts())
    assert np.all(host >= device) and np.any(host > device)
    xv, hv = _points()
    assert make_search("improved_linked_list", BOX, skin=SKIN)._host_counts(xv, hv) is None
    assert make_search("adt", BOX, skin=SKIN)._host_counts(xv, np.full(len(xv), 0.025)) is None


def test_allocate_unbuilt_cell_list_compiles_no_search(monkeypatch):
    """``allocate(built=False)`` of a cell list with one h runs no device search (no stage 1, no stage 2) and
    sizes the list as the built allocation does (same capacities, tiers and needs)."""
    x = np.random.default_rng(3).uniform(0, 1, (2000, 2))
    h = np.full(len(x), 0.025)
    search = make_search("improved_linked_list", BOX, skin=SKIN)
    built = search.allocate(x, h, tiers=2)

    def refuse(*a, **k):
        raise AssertionError("the host ran a search stage")

    monkeypatch.setattr(base, "_pairs_jit", refuse)
    monkeypatch.setattr(base, "_compact_jit", refuse)
    stale = search.allocate(x, h, tiers=2, built=False)
    assert stale.capacity == built.capacity and stale.tiers == built.tiers
    assert np.array_equal(np.asarray(stale.need), np.asarray(built.need))
