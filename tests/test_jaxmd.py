"""The optional jax-md neighbour search (``jsph[jaxmd]``) finds exactly the pairs of jsph's own
searches and of a brute-force distance matrix (constant h; skipped without jax-md)."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("jax_md", reason="jax-md is the optional extra jsph[jaxmd]")

from jsph.neighbors import find_pairs  # noqa: E402
from jsph.neighbors._jaxmd import JaxMDSearch, find_pairs_jaxmd  # noqa: E402


def _brute(x, cutoff):
    d = np.linalg.norm(x[:, None] - x[None], axis=-1)
    i, j = np.nonzero(np.triu(d < cutoff, 1))
    return i, j


@pytest.mark.parametrize("dim,n,h", [(2, 900, 0.03), (3, 700, 0.06)])
def test_same_pairs_as_jsph_and_brute_force(dim, n, h):
    x = np.random.default_rng(dim).uniform(0, 1, (n, dim))  # float64: no pair at the cut-off within round-off
    i, j = find_pairs_jaxmd(x, h, kappa=2.0)
    bi, bj = _brute(x, 2.0 * h)
    np.testing.assert_array_equal(i, bi)
    np.testing.assert_array_equal(j, bj)
    for method in ("improved_linked_list", "adt"):
        si, sj = find_pairs(x, h, method=method)
        np.testing.assert_array_equal(i, si)
        np.testing.assert_array_equal(j, sj)


def test_periodic_update_in_jit_matches_brute_force():
    import jax

    L, cutoff = 1.0, 0.1
    rng = np.random.default_rng(3)
    x = rng.uniform(0, L, (500, 2))
    search = JaxMDSearch([L, L], cutoff, skin=0.02, periodic=True)
    nbrs = search.allocate(x)
    x2 = (x + rng.normal(0, 0.003, x.shape)) % L
    nbrs = jax.jit(search.update)(x2, nbrs)
    assert not bool(nbrs.did_buffer_overflow)
    idx = np.asarray(search.idx(nbrs))
    d = x2[:, None] - x2[None]
    d -= L * np.round(d / L)
    close = np.linalg.norm(d, axis=-1) < cutoff
    np.fill_diagonal(close, False)
    listed = np.zeros_like(close)
    rows = np.repeat(np.arange(len(x)), idx.shape[1])
    keep = idx.ravel() < len(x)
    listed[rows[keep], idx.ravel()[keep]] = True
    assert np.all(listed[close]), "every pair inside the cut-off is listed (the skin may add more)"


def test_variable_h_rejected():
    with pytest.raises(ValueError, match="scalar h"):
        find_pairs_jaxmd(np.zeros((4, 2)) + np.arange(4)[:, None], np.array([0.1, 0.2, 0.1, 0.1]))
