"""Requested vs reached stretching ratio of a graded fill, and what to change when it falls short.

The layer law (``_layers.py``) grows the spacing by ``growth`` per layer from dx_min at the region
of interest (ROI) up to ratio * dx_min. Reaching the ratio takes a distance from the ROI of

    D(ratio, growth) = sum_{k=0}^{K} t_k,    K = ceil(log ratio / log growth),

the band layer t_0 = dx_min plus the growing layers up to and including the first layer of
ratio * dx_min. A fill region that reaches only a distance A < D from its ROI stops growing early,
at the spacing the layer law has at A: the model is then less stretched (more particles) than asked.
:func:`graded_reach` measures the reached ratio of a :class:`GradedSet` and says why and what would
reach the requested one (a larger region, a larger growth factor, a region of interest that leaves
more room); scenes warn with :class:`GradedReachWarning` and record the reached ratio.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from ._layers import nominal_thickness
from ._result import GradedSet
from ._roi import AbstractROI

#: the ratio counts as reached within this relative shortfall (the per-side fitting of
#: ``fit_layers`` stretches or shrinks the far layers by up to FAR_STRETCH = 5 %)
REACH_TOLERANCE = 0.05


class GradedReachWarning(UserWarning):
    """A graded model reaches a smaller stretching ratio than requested (see :func:`graded_reach`)."""


def distance_to_reach(ratio: float, growth: float, dx_min: float) -> float:
    """D(ratio, growth): distance from the ROI that the layer law needs to reach ratio * dx_min."""
    if ratio <= 1.0:
        return dx_min
    k = int(math.ceil(math.log(ratio) / math.log(growth) - 1e-12))
    return float(np.sum(nominal_thickness(k + 1, dx_min=dx_min, ratio=ratio, growth=growth, n_band=1)))


def growth_to_reach(ratio: float, available: float, dx_min: float) -> float | None:
    """Smallest growth (on a 0.005 grid in (1, 2]) whose layers reach ``ratio`` within ``available``
    (None: not even 2). D is not monotone in the growth (it rises while the layer count K stays and
    drops when K does), so the grid is scanned rather than bisected."""
    for g in np.arange(1.005, 2.0 + 1e-9, 0.005):
        if distance_to_reach(ratio, float(g), dx_min) <= available:
            return float(round(g, 3))
    return None


class GradedReach(NamedTuple):
    """requested / reached: dx_max/dx_min asked for and obtained (max spacing / dx_min); available:
    how far the region extends from its ROI; needed: D(requested, growth); growth; growth_needed: the
    smallest growth that fits the ratio into ``available`` (None: none <= 2 does); where: the region."""

    requested: float
    reached: float
    available: float
    needed: float
    growth: float
    growth_needed: float | None
    dx_min: float
    where: str

    @property
    def short(self) -> bool:
        return self.reached < (1.0 - REACH_TOLERANCE) * self.requested

    def message(self) -> str:
        """One line: reached ratio, why, and what to change."""
        dx = self.dx_min
        fix = [f"enlarge the region to extend >= {self.needed:.4g} ({self.needed / dx:.0f} dx) from its fine region"]
        if self.growth_needed is not None:
            fix.append(f"set growth = {self.growth_needed:g} (--set growth=...)")
        fix.append("make fewer faces fine (region of interest) so that the region is farther from them")
        fix.append(f"or ask for graded <= {self.reached:.3g}")
        return (f"graded: requested stretching ratio {self.requested:g} but {self.where} reaches only "
                f"{self.reached:.3g}: it extends {self.available:.4g} ({self.available / dx:.0f} dx) from its fine "
                f"region, and growing from dx_min to {self.requested:g} dx_min at growth {self.growth:g} takes "
                f"{self.needed:.4g} ({self.needed / dx:.0f} dx); to reach it, " + ", ".join(fix))


def graded_reach(fill: GradedSet, *, dx_min: float, ratio: float, growth: float, roi: AbstractROI, lo=None,
                 hi=None, where: str = "the fill") -> GradedReach:
    """Reached ratio of ``fill`` (a :func:`graded_fill` result for these arguments) and the distances
    that explain it. ``lo``/``hi``: the fill box (for ROIs that default to it)."""
    spacing = np.asarray(fill.spacing, np.float64)
    reached = float(spacing.max() / dx_min) if spacing.size else 1.0
    if spacing.size:
        d = roi.distance(fill.position, lo, hi)
        available = float(np.max(d + 0.5 * spacing))
    else:
        available = 0.0
    needed = distance_to_reach(ratio, growth, dx_min)
    return GradedReach(float(ratio), reached, available, needed, float(growth),
                       growth_to_reach(ratio, available, dx_min), float(dx_min), where)
