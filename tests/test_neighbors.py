"""Neighbour searches: every exact method finds exactly the pairs of all_pairs and of scipy.

Reference pair set: scipy's cKDTree queried with the largest radius kappa h_max, then filtered
with the symmetric criterion r < kappa (h_i + h_j) / 2 (float64). Point sets: uniform lattices,
random points, graded lattices with stretching ratio 5 and 100 (the seed's NNPS models, smaller),
clusters, points exactly on cell boundaries, coincident points, a single particle, the empty set,
in 2D and 3D, float32 and float64, open and periodic boxes. Hypothesis draws the point sets from
a few fixed sizes (each distinct shape compiles the search once).

Float32: the methods compute in float32 and must agree with all_pairs exactly; against the
float64 reference, pairs whose distance lies within a few ulps of the cut-off are ambiguous and
are excluded from the comparison.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from scipy.spatial import cKDTree

from jsph.geometry import seed_nnps_model
from jsph.neighbors import (
    OVERFLOW_CELL,
    OVERFLOW_NEIGHBORS,
    OVERFLOW_STACK,
    VARIABLE_H,
    BalancedADT,
    LinkedList,
    find_pairs,
    make_search,
)
from jsph.space import Box

KAPPA = 2.0
EXACT = ["improved_linked_list", "adt"]  # linked_list is exact for constant h only (tested apart)
SETTINGS = settings(max_examples=3, deadline=None, derandomize=True,
                    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])


# ---- reference ---------------------------------------------------------------------------------
def reference_pairs(x, h, kappa=KAPPA, box_length=None):
    """(pairs, ambiguous): sets of (i, j), i < j, from cKDTree in float64, kept when
    r^2 < (kappa h_ij)^2 (the methods' arithmetic); ``ambiguous`` holds the pairs with
    |r - cut| < 1e-5 cut, whose float32 verdict may differ."""
    x = np.asarray(x, np.float64)
    h = np.asarray(h, np.float64)
    if len(x) < 2:
        return set(), set()
    if box_length is not None:
        tree = cKDTree(np.mod(x, box_length), boxsize=box_length)
    else:
        tree = cKDTree(x)
    cand = tree.query_pairs(kappa * h.max() * (1 + 1e-9), output_type="ndarray")
    if len(cand) == 0:
        return set(), set()
    i, j = cand[:, 0], cand[:, 1]
    d = x[i] - x[j]
    if box_length is not None:
        d -= box_length * np.round(d / box_length)
    r2 = np.sum(d * d, axis=1)
    r = np.sqrt(r2)
    cut = kappa * (0.5 * (h[i] + h[j]))
    lo, hi = np.minimum(i, j), np.maximum(i, j)
    keep = r2 < cut * cut
    amb = np.abs(r - cut) < 1e-5 * cut
    return set(zip(lo[keep].tolist(), hi[keep].tolist())), set(zip(lo[amb].tolist(), hi[amb].tolist()))


def pairs_of(nbrs):
    """Unordered pairs of a NeighborList; asserts that both directions are present, no self."""
    idx = np.asarray(nbrs.idx)
    n = idx.shape[0]
    rows = np.repeat(np.arange(n), idx.shape[1])
    cols = idx.ravel()
    m = cols < n
    rows, cols = rows[m], cols[m]
    assert not np.any(rows == cols), "a particle lists itself"
    fwd = set(zip(rows[rows < cols].tolist(), cols[rows < cols].tolist()))
    bwd = set(zip(cols[rows > cols].tolist(), rows[rows > cols].tolist()))
    assert fwd == bwd, "neighbour lists are not symmetric"
    assert len(fwd) * 2 == len(rows), "a pair is listed twice in a row"
    return fwd


def alloc(search, x, h):
    """allocate with the capacities rounded (K to a multiple of 8, the ADT frontier not trimmed):
    examples of one shape then share one compilation."""
    return search.allocate(jnp.asarray(x), jnp.asarray(h), k_multiple=8, fit=False)


def assert_same(found, ref, ambiguous, float32):
    if float32:
        found, ref = found - ambiguous, ref - ambiguous
    missing, extra = ref - found, found - ref
    assert not missing and not extra, f"{len(missing)} missing, {len(extra)} extra, e.g. {sorted(missing | extra)[:5]}"


# ---- point sets (each kind has a fixed size: few compilations) ------------------------------
def lattice(dim, n_side, dx=0.02, hdx=1.23):
    g = (np.arange(n_side) + 0.5) * dx
    x = np.stack(np.meshgrid(*[g] * dim, indexing="ij"), axis=-1).reshape(-1, dim)
    return x, np.full(len(x), hdx * dx)


def point_set(kind, dim, seed):
    rng = np.random.default_rng(seed)
    n = 400 if dim == 2 else 512
    if kind == "lattice":
        x, h = lattice(dim, 20 if dim == 2 else 8)
        x = x + rng.uniform(-1e-3, 1e-3, size=dim)  # random offset of the whole lattice
    elif kind == "random":
        x = rng.random((n, dim))
        h = (0.8 + 0.4 * rng.random(n)) * 1.23 * n ** (-1 / dim)
    elif kind in ("graded5", "graded100"):
        ratio = 5.0 if kind == "graded5" else 100.0
        gs = seed_nnps_model(ratio, n_side=20 if dim == 2 else 8, dim=dim)
        x, h = gs.position, 1.23 * gs.spacing
    elif kind == "clusters":
        centres = rng.random((4, dim))
        x = centres[rng.integers(0, 4, n)] + 0.01 * rng.standard_normal((n, dim))
        h = (0.5 + rng.random(n)) * 0.004
    elif kind == "boundaries":
        # points on multiples of the cell edge kappa*h (cell lists: exactly on cell faces)
        h = np.full(n, 0.05)
        x = rng.integers(0, 8, size=(n, dim)) * (KAPPA * 0.05) + rng.choice([0.0, 1e-12], size=(n, dim))
    elif kind == "coincident":
        x = np.repeat(rng.random((8, dim)), 50, axis=0)[:n]
        x[: n // 2] += 1e-3 * rng.random((n // 2, dim))
        h = np.full(len(x), 0.01) * (1 + rng.random(len(x)))
    else:
        raise ValueError(kind)
    return np.asarray(x, np.float64), np.asarray(h, np.float64)


KINDS = ["lattice", "random", "graded5", "graded100", "clusters", "boundaries", "coincident"]


def cast(x, h, dtype):
    return x.astype(dtype), h.astype(dtype)


# ---- exactness ----------------------------------------------------------------------------------
@pytest.mark.parametrize("method", EXACT)
@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("f32", [False, True])
@SETTINGS
@given(kind=st.sampled_from(KINDS), seed=st.integers(0, 2**16))
def test_exact_against_reference(method, dim, f32, kind, seed):
    x, h = point_set(kind, dim, seed)
    dtype = np.float32 if f32 else np.float64
    xc, hc = cast(x, h, dtype)
    ref, amb = reference_pairs(xc, hc)
    i, j = find_pairs(xc, hc, method=method, kappa=KAPPA)
    found = set(zip(i.tolist(), j.tolist()))
    assert_same(found, ref, amb, f32)
    # all_pairs computes in the same precision: no ambiguity allowed
    ia, ja = find_pairs(xc, hc, method="all_pairs", kappa=KAPPA)
    assert found == set(zip(ia.tolist(), ja.tolist()))


@pytest.mark.parametrize("method", ["all_pairs", "linked_list", "improved_linked_list", "adt"])
@pytest.mark.parametrize("dim", [2, 3])
def test_constant_h_lattice_all_methods(method, dim):
    """Uniform lattice with constant h: every method (the classic linked list included)."""
    x, h = lattice(dim, 20 if dim == 2 else 8)  # the sizes of point_set: shared compilations
    ref, _ = reference_pairs(x, h)
    i, j = find_pairs(x, h, method=method)
    assert set(zip(i.tolist(), j.tolist())) == ref


@pytest.mark.parametrize("method", ["all_pairs", "linked_list", "improved_linked_list", "adt"])
def test_pairs_exactly_at_cutoff_are_excluded(method):
    """Power-of-two lattice with kappa h = 2 dx exactly: r = cut is not a pair (strict <)."""
    dx = 0.25
    x, _ = lattice(2, 8, dx=dx)
    h = np.full(len(x), 1.0 * dx)  # kappa h = 2 dx, a lattice distance, exactly representable
    i, j = find_pairs(x, h, method=method)
    r = np.linalg.norm(x[i] - x[j], axis=1)
    assert np.all(r < 2 * dx) and len(i) == len(reference_pairs(x, h)[0])
    assert np.isclose(r.max(), np.sqrt(2) * dx)


@pytest.mark.parametrize("method", ["all_pairs", "linked_list", "improved_linked_list", "adt"])
@pytest.mark.parametrize("n", [0, 1])
def test_empty_and_single(method, n):
    x = np.random.default_rng(0).random((n, 2))
    i, j = find_pairs(x, np.full(n, 0.1), method=method)
    assert i.shape == (0,) and j.shape == (0,)
    box = Box([0, 0], [1, 1])
    nb = alloc(make_search(method, box), x, np.full((n,), 0.1))
    assert nb.idx.shape[0] == n and int(nb.overflow) == 0


@pytest.mark.parametrize("method", EXACT)
@pytest.mark.parametrize("dim,f32", [(2, False), (3, True)])
@settings(max_examples=3, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 2**16))
def test_periodic_box(method, dim, f32, seed):
    """Periodic box: pairs across the faces by the minimum image (reference: cKDTree boxsize)."""
    rng = np.random.default_rng(seed)
    n = 300 if dim == 2 else 400
    L = 1.0
    x = rng.random((n, dim)) * L
    x[: n // 10, 0] = rng.choice([0.0, L * (1 - 1e-7)], n // 10)  # on the periodic faces
    h = (0.7 + 0.6 * rng.random(n)) * 1.23 * n ** (-1 / dim)
    dtype = np.float32 if f32 else np.float64
    xc, hc = cast(x, h, dtype)
    box = Box([0.0] * dim, [L] * dim, periodic=[True] * dim)
    nb = alloc(make_search(method, box), xc, hc)
    assert int(nb.overflow) == 0
    ref, amb = reference_pairs(xc, hc, box_length=L)
    assert_same(pairs_of(nb), ref, amb, f32)


def test_mixed_periodic_axes():
    """Periodic in x only (a channel): ADT and the improved linked list agree with the reference."""
    rng = np.random.default_rng(3)
    x = rng.random((400, 2)) * [2.0, 1.0]
    h = np.full(400, 0.06)
    box = Box([0, 0], [2.0, 1.0], periodic=[True, False])
    # reference: replicate the points by +-Lx and keep minimum-image pairs
    d = x[:, None, :] - x[None, :, :]
    d[..., 0] -= 2.0 * np.round(d[..., 0] / 2.0)
    r = np.sqrt((d**2).sum(-1))
    ii, jj = np.nonzero(np.triu(r < KAPPA * 0.06, 1))
    ref = set(zip(ii.tolist(), jj.tolist()))
    for method in EXACT:
        nb = alloc(make_search(method, box), x, h)
        assert pairs_of(nb) == ref, method


def test_pair_h_max_criterion():
    """The 'max' criterion (r < kappa max(h_i, h_j)) is exact too (bounds use node max h)."""
    x, h = point_set("graded100", 2, 0)
    box = Box([-1, -1], [10, 10])
    d = np.sqrt(((x[:, None] - x[None]) ** 2).sum(-1))
    ii, jj = np.nonzero(np.triu(d < KAPPA * np.maximum(h[:, None], h[None]), 1))
    ref = set(zip(ii.tolist(), jj.tolist()))
    for method in ["all_pairs"] + EXACT:
        nb = alloc(make_search(method, box, pair_h="max"), x, h)
        assert pairs_of(nb) == ref, method


# ---- the classic linked list and variable h --------------------------------------------------
def test_linked_list_refuses_variable_h():
    x, h = point_set("graded5", 2, 0)
    search = LinkedList(Box([-1, -1], [1, 1]))
    with pytest.raises(ValueError, match=r"h: .*improved_linked_list.*adt"):
        search.allocate(x, h)
    with pytest.raises(ValueError, match="h_const"):
        LinkedList(Box([-1, -1], [1, 1]), allow_variable_h=True)


def test_linked_list_flags_variable_h_inside_jit():
    x, h = lattice(2, 12)
    search = LinkedList(Box([0, 0], [0.3, 0.3]))
    nb = search.allocate(x, h)
    h2 = jnp.asarray(h).at[0].mul(1.5)  # h no longer constant: the update flags it
    new = jax.jit(search.update)(jnp.asarray(x), h2, nb)
    assert int(new.overflow) & VARIABLE_H
    with pytest.raises(ValueError, match="h: linked_list needs a constant"):
        search.reallocate(jnp.asarray(x), h2, new)


def test_linked_list_opt_in_misses_pairs_on_graded_set():
    """The failure the seed describes, measured: one h for a graded set misses pairs."""
    gs = seed_nnps_model(5.0, n_side=24)
    x, h = gs.position, 1.23 * gs.spacing
    ref, _ = reference_pairs(x, h)
    h_const = float(np.median(h))
    i, j = find_pairs(x, h, method="linked_list", allow_variable_h=True, h_const=h_const)
    found = set(zip(i.tolist(), j.tolist()))
    missed, spurious = ref - found, found - ref
    assert len(missed) > 0.05 * len(ref), (len(missed), len(ref))  # misses coarse-region pairs
    assert len(spurious) > 0  # and keeps fine-region pairs that are not neighbours
    # every pair it keeps satisfies its own criterion r < kappa h_const
    r = np.linalg.norm(x[i] - x[j], axis=1)
    assert np.all(r < KAPPA * h_const)


# ---- capacities: overflow detected, recovered, nothing lost; no retracing -----------------------
@pytest.mark.parametrize("method", ["linked_list", "improved_linked_list", "adt"])
def test_update_no_retrace_then_overflow_and_recovery(method):
    """A jitted step calling ``update`` traces once over many steps (Verlet rebuilds included).
    Then a corner of the lattice is compressed: the update flags the overflow (cells or K),
    ``reallocate`` grows the capacities and the rebuilt list is exact, nothing lost."""
    traces = []
    x, h = lattice(2, 20)
    box = Box([0, 0], [0.45, 0.45])
    search = make_search(method, box, skin=0.004)
    nb = search.allocate(x, h)

    @jax.jit
    def step(pos, nbrs):
        traces.append(1)
        return search.update(pos, jnp.asarray(h), nbrs)

    rng = np.random.default_rng(0)
    pos = jnp.asarray(x)
    for _ in range(8):
        pos = pos + 4e-4 + jnp.asarray(rng.uniform(-3e-4, 3e-4, pos.shape))
        nb = step(pos, nb)
    assert len(traces) == 1
    assert int(nb.overflow) == 0 and int(nb.n_builds) > 1  # it did rebuild on the way
    assert pairs_of(nb) >= reference_pairs(np.asarray(pos), h)[0]  # a Verlet list: a superset

    x2 = np.asarray(pos).copy()
    corner = (x[:, 0] < 0.12) & (x[:, 1] < 0.12)
    x2[corner] = x2[corner] * 0.25  # 36 particles squeezed into a small corner
    new = step(jnp.asarray(x2), nb)
    assert len(traces) == 1
    code = int(new.overflow)
    if method == "adt":
        assert code & OVERFLOW_NEIGHBORS
    else:  # the cells overflow first (their truncated contents may not overflow K yet)
        assert code & OVERFLOW_CELL
    again = search.reallocate(jnp.asarray(x2), jnp.asarray(h), new)
    assert int(again.overflow) == 0
    found = pairs_of(again)
    ref = reference_pairs(x2, h)[0]
    assert found >= ref  # nothing lost
    i, j = np.array(sorted(found)).T
    within = np.linalg.norm(x2[i] - x2[j], axis=1) < KAPPA * 0.5 * (h[i] + h[j])
    assert set(zip(i[within].tolist(), j[within].tolist())) == ref  # the rest is the skin


def test_adt_frontier_overflow_and_growth():
    """A too-small traversal frontier sets OVERFLOW_STACK; allocate grows it until exact."""
    x, h = point_set("random", 2, 1)
    box = Box([0, 0], [1, 1])
    search = BalancedADT(box, leaf_size=8)
    from jsph.neighbors._base import _pairs_jit

    _, _, overflow, info = _pairs_jit(search, jnp.asarray(x), jnp.asarray(h), (2,))
    assert int(overflow) & OVERFLOW_STACK and int(info[0]) > 2
    nb = alloc(search, x, h)
    assert nb.capacity[0] >= int(info[0]) and int(nb.overflow) == 0
    assert pairs_of(nb) == reference_pairs(x, h)[0]


def test_find_pairs_interface():
    x, h = point_set("random", 2, 5)
    i, j = find_pairs(x, h, method="adt")
    assert i.dtype == np.int64 and np.all(i < j)
    assert np.all(np.diff(i) >= 0)
    with pytest.raises(ValueError, match="method"):
        find_pairs(x, h, method="octree")
    with pytest.raises(ValueError, match="h"):
        find_pairs(x, -h, method="adt")
    with pytest.raises(ValueError, match="positions"):
        find_pairs(x[:, :1].ravel(), h, method="adt")
