"""Neighbour counts on the host (scipy's cKDTree) for sizing a list without compiling a device search.

``allocate(..., built=False)`` (the run's start: the start state rebuilds the list at once) needs only the
counts of the start positions to size K; the cell lists measure their own capacities on the host anyway
(cell edge from h, occupancy by binning). For one smoothing length the pair criterion of every method,
``r_ij < kappa h_ij + skin`` with h_ij = h (mean and max agree), is a radius query: the count of particle i
is the number of j != i within ``kappa h + skin`` (minimum image on periodic axes).

The radius is taken ``1 + RADIUS_MARGIN`` longer: a pair at the cut-off to within round-off (the device's
float32 test may keep it) is counted, so the host's counts are never below the device build's: K is one
too large at worst, never too small (and the run's start state checks its own build's overflow bits).
Variable h (graded models) is left to the device's stage 1: its criterion depends on both particles' h.
"""

from __future__ import annotations

import numpy as np

#: relative lengthening of the query radius (float32 rounding of r^2 and the cut-off is ~1e-7 relative)
RADIUS_MARGIN = 1e-6
#: the smoothing lengths count as one value when their spread is below this fraction of the largest
H_SPREAD = 1e-6


def uniform_h_counts(box, position: np.ndarray, h: np.ndarray, kappa: float,
                     skin: float) -> np.ndarray | None:
    """Counts [N] int32 of neighbours per particle for (nearly) one h; None where h varies (graded models)."""
    n = position.shape[0]
    if n == 0:
        return np.zeros((0,), np.int32)
    h = np.asarray(h, np.float64)
    h_max = float(h.max())
    if float(h.max() - h.min()) > H_SPREAD * h_max:
        return None
    from scipy.spatial import cKDTree

    radius = (kappa * h_max + skin) * (1.0 + RADIUS_MARGIN)
    x = np.asarray(position, np.float64)
    lo, length = np.asarray(box.lo, np.float64), np.asarray(box.length, np.float64)
    data = np.empty_like(x)
    size = np.empty(x.shape[1])
    for a, per in enumerate(box.periodic):
        if per:  # wrapped into [0, L): cKDTree's torus on this axis
            col = np.mod(x[:, a] - lo[a], length[a])
            data[:, a] = np.where(col >= length[a], 0.0, col)
            size[a] = length[a]
        else:  # a torus longer than the particles' extent plus twice the radius: no pair wraps
            col = x[:, a] - x[:, a].min() + radius
            data[:, a] = col
            size[a] = float(col.max()) + 4.0 * radius + 1.0
    tree = cKDTree(data, boxsize=size)
    counts = tree.query_ball_point(data, radius, return_length=True) - 1  # less the particle itself
    return np.asarray(counts, np.int32)
