"""Uniform cell-centred lattice filling an axis-aligned box."""

from __future__ import annotations

import numpy as np

from ._checks import check_box, check_positive
from ._result import GradedSet

#: relative slack when counting cells: (hi - lo)/dx = 9.9999999 still gives 10 cells
_COUNT_SLACK = 1e-6


def cell_counts(lo, hi, dx) -> np.ndarray:
    """Cells per axis, floor((hi - lo)/dx) with a 1e-6 relative slack for round-off."""
    return np.floor((np.asarray(hi) - np.asarray(lo)) / dx + _COUNT_SLACK).astype(np.int64)


def lattice(lo, hi, dx) -> np.ndarray:
    """Cell-centred uniform lattice in the box ``[lo, hi]`` (2D or 3D), [N, d] float64.

    x = lo + (k + 1/2) dx, k = 0 .. n_a - 1 on axis a, n_a = floor((hi_a - lo_a)/dx) (with a
    1e-6 relative slack, so ``L/dx`` that is an integer up to round-off counts fully). The cells
    tile ``[lo, lo + n dx]``; when an edge is not a multiple of dx the remainder (< dx) is left
    empty on the ``hi`` side. Ordering is C order over the axes (last axis fastest), which is
    also the order of :func:`jsph.geometry.graded_fill` with ``ratio=1``.
    """
    lo, hi = check_box(lo, hi, where="lattice")
    dx = check_positive(dx, "dx", where="lattice")
    n = cell_counts(lo, hi, dx)
    if np.any(n < 1):
        raise ValueError(
            f"lattice: dx={dx} is larger than the box edge {(hi - lo).tolist()} (need dx <= hi - lo)"
        )
    axes = [lo[a] + (np.arange(n[a]) + 0.5) * dx for a in range(lo.size)]
    grid = np.meshgrid(*axes, indexing="ij")
    return np.stack([g.ravel() for g in grid], axis=1)


def uniform_fill(lo, hi, dx) -> GradedSet:
    """:func:`lattice` with its constant spacing, as a :class:`GradedSet`."""
    x = lattice(lo, hi, dx)
    return GradedSet(x, np.full(x.shape[0], float(dx)))
