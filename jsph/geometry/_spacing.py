"""The graded fill's spacing law as a field, and cells along a segment that follow a spacing field.

Used where particles are laid out along a surface rather than in a box (the dummy-wall layers of a
graded tank, ``jsph/scenes/_walls.py``): the wall spacing then follows the same law as the fluid
next to it.
"""

from __future__ import annotations

import numpy as np

from ._checks import check_growth, check_positive, check_ratio
from ._roi import AbstractROI


def graded_spacing(position, roi: AbstractROI, *, dx_min, ratio, growth, lo=None, hi=None) -> np.ndarray:
    """Nominal spacing [N] of :func:`graded_fill`'s layer law at the points ``position`` [N, d].

    s(d) = clip((dx_min + (growth - 1) d) / ((1 + growth) / 2), dx_min, ratio dx_min), d the
    ROI's Chebyshev distance (:meth:`AbstractROI.distance`). This is the continuous law through
    the layer centres of a face ROI: layer k (thickness t_k = dx_min growth^k after one dx_min
    layer) starts at c_k with t_k = dx_min + (growth - 1) c_k, and its centre is d_k = c_k + t_k/2.
    ``lo``/``hi``: the fill box, for ROIs that default to it.
    """
    where = "graded_spacing"
    dx_min = check_positive(dx_min, "dx_min", where=where)
    ratio = check_ratio(ratio, where=where)
    growth = check_growth(growth, where=where)
    d = roi.distance(position, lo, hi)
    s = (dx_min + (growth - 1.0) * d) / (0.5 * (1.0 + growth))
    return np.clip(s, dx_min, ratio * dx_min)


def graded_edges(a: float, b: float, spacing, *, dx_min: float) -> np.ndarray:
    """Cell edges a = u_0 < u_1 < ... < u_n = b on a segment, with widths following ``spacing``.

    spacing  callable u [M] -> target width [M] (> 0, >= ``dx_min``), e.g. :func:`graded_spacing`
             evaluated along the segment.
    Equidistribution: with Phi(u) = int_a^u du' / spacing(u') (the number of target-width cells up to
    u), n = max(1, round(Phi(b))) and u_k = Phi^-1(k Phi(b) / n), so every cell holds the same
    share of Phi and its width is spacing(u) to within the rounding factor Phi(b)/n (<= 1 + 1/(2n))
    and the variation of spacing across one cell. A spacing that changes by (growth - 1) per unit
    distance (the graded law) gives neighbouring cells a width ratio of about growth. The cells
    tile [a, b] exactly. Phi is integrated with the trapezoid rule on a grid of dx_min/32.
    Returns [n + 1] float64.
    """
    a, b = float(a), float(b)
    dx_min = check_positive(dx_min, "dx_min", where="graded_edges")
    if not b > a:
        raise ValueError(f"graded_edges: need a < b, got a={a}, b={b}")
    m = int(np.ceil((b - a) / (dx_min / 32.0))) + 1
    u = np.linspace(a, b, m)
    s = np.asarray(spacing(u), np.float64).reshape(m)
    if not np.all(np.isfinite(s) & (s > 0)):
        raise ValueError("graded_edges: spacing(u) must be finite and > 0 on the segment")
    phi = np.concatenate([[0.0], np.cumsum(0.5 * (1.0 / s[1:] + 1.0 / s[:-1]) * np.diff(u))])
    n = max(1, round(phi[-1]))
    edges = np.interp(np.linspace(0.0, phi[-1], n + 1), phi, u)
    edges[0], edges[-1] = a, b
    return edges
