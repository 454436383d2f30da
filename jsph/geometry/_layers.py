"""The 1D layer law of the graded fill: how thick each particle layer is, and how whole layers fit a gap.

Nominal law (Shi et al. 2017's "particle diffusion": dense near the region of interest, sparse away):
``n_band`` layers of thickness dx_min, then each layer ``growth`` times the previous one, capped at
dx_max = ratio * dx_min,

    t_k = dx_min * min(ratio, growth ** max(0, k - n_band + 1)),    k = 0, 1, 2, ...

so the spacing grows geometrically per layer, i.e. linearly with distance, ds/dd = growth - 1.
A gap of length G (from the region of interest to the edge of the fill box) gets the K whole layers
whose nominal total c_K is closest to G, all stretched by the same factor f = G / c_K. Stretching
keeps every ratio t_{k+1}/t_k, so the growth bound holds exactly; the spacing is off the nominal
law by f, |f - 1| <~ t_K / (2 c_K) (a few per cent once K >~ 10; up to 1.5 for a gap of one layer).
"""

from __future__ import annotations

import numpy as np


def _ramp_integral(x: np.ndarray, top: float) -> np.ndarray:
    """Antiderivative of clip(x, 0, top) (zero for x <= 0)."""
    x = np.maximum(x, 0.0)
    return np.where(x <= top, 0.5 * x**2, 0.5 * top**2 + top * (x - top))


def nominal_thickness(
    n: int, *, dx_min: float, ratio: float, growth: float, n_band: int, smooth: float = 0.0
) -> np.ndarray:
    """The first n nominal layer thicknesses t_k, [n].

    log(t_k / dx_min) = log(growth) * p_k with p_k the ramp clip(k - n_band + 1, 0, P),
    P = log(ratio)/log(growth), box-averaged over ``smooth`` layers (and delayed by smooth/2 so the
    band keeps n_band layers). Averaging keeps the slope of p in [0, 1], so every ratio
    t_{k+1}/t_k stays in [1, growth]; it rounds off the two kinks of the profile (where the
    growth starts and where it stops at dx_max), which is where the kernel-sum density error of a
    graded set peaks.
    """
    k = np.arange(n, dtype=np.float64)
    top = np.log(ratio) / np.log(growth) if ratio > 1 else 0.0
    k0 = n_band - 1 + 0.5 * smooth
    if smooth > 0:
        p = (_ramp_integral(k - k0 + 0.5 * smooth, top) - _ramp_integral(k - k0 - 0.5 * smooth, top)) / smooth
    else:
        p = np.clip(k - k0, 0.0, top)
    return dx_min * np.minimum(ratio, np.exp(p * np.log(growth)))


def band_layers(band: float, dx_min: float) -> int:
    """Layers of thickness dx_min that cover a fine band of width ``band`` (at least one)."""
    return max(1, round(band / dx_min))


#: largest relative stretch of the dx_max layers when the residual goes there alone
FAR_STRETCH = 0.05


def fit_layers(
    gap: float, *, dx_min: float, ratio: float, growth: float, n_band: int, smooth: float = 0.0
) -> np.ndarray:
    """Cumulative layer boundaries 0 = c_0 < c_1 < ... < c_K = gap for a gap of length ``gap``, [K + 1].

    ``gap`` = 0 gives ``[0.0]`` (no layer). For K = the whole-layer counts just below and above
    the gap, the residual gap - c_K is absorbed by one of (in order of preference)
      a) the layers already at dx_max (stretch within +-FAR_STRETCH),
      b) all layers past the band, shrunk only (so the band stays at dx_min and no ratio
         t_{k+1}/t_k grows past ``growth``),
      c) all K layers by one factor (the only choice when the gap is within the band),
    and the option that changes the layers least (smallest |log factor|) is used. The band and
    the graded layers then keep the nominal law wherever the gap allows it, which keeps the
    frames around a point self-similar (see ``graded_fill``).
    """
    if gap <= 0.0:
        return np.zeros(1)
    n_grow = int(np.ceil(np.log(ratio) / np.log(growth))) + 1 if ratio > 1 else 0
    n_max = n_band + n_grow + int(np.ceil(smooth)) + int(np.ceil(gap / (ratio * dx_min))) + 2
    t_all = nominal_thickness(n_max, dx_min=dx_min, ratio=ratio, growth=growth, n_band=n_band, smooth=smooth)
    c = np.cumsum(t_all)
    k_lo = int(np.searchsorted(c, gap, side="right"))  # layers whose total is <= gap
    best = None
    for k in {max(1, k_lo), k_lo + 1}:
        t = t_all[:k]
        r = gap - t.sum()
        far = t >= ratio * dx_min * (1 - 1e-12) if ratio > 1 else np.zeros(k, bool)
        graded = np.arange(k) >= n_band
        options = []
        if far.any() and abs(r / t[far].sum()) <= FAR_STRETCH:
            options.append((0, far, 1 + r / t[far].sum()))
        if graded.any() and r <= 0 and -r < t[graded].sum():
            options.append((1, graded, 1 + r / t[graded].sum()))
        options.append((2, np.ones(k, bool), gap / t.sum()))
        for rank, which, f in options:
            score = (abs(np.log(f)), rank)
            if best is None or score < best[0]:
                best = (score, np.where(which, t * f, t))
    c = np.concatenate([[0.0], np.cumsum(best[1])])
    c[-1] = gap
    return c
