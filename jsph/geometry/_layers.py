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


def nominal_thickness(n: int, *, dx_min: float, ratio: float, growth: float, n_band: int,
                      smooth: float = 0.0) -> np.ndarray:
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
    return max(1, int(round(band / dx_min)))


#: largest relative stretch of the dx_max layers for the residual to go there alone
FAR_STRETCH = 0.05


def fit_layers(gap: float, *, dx_min: float, ratio: float, growth: float, n_band: int,
               smooth: float = 0.0) -> np.ndarray:
    """Cumulative layer boundaries 0 = c_0 < c_1 < ... < c_K = gap for a gap of length ``gap``, [K + 1].

    ``gap`` = 0 gives ``[0.0]`` (no layer). K is the count whose nominal total is closest to ``gap``
    in log terms (K >= 1). The residual gap - c_K goes into the layers already at dx_max when that
    stretches them by at most ``FAR_STRETCH`` (the band and the graded layers then keep the exact
    nominal law, which keeps the frames around a point self-similar, see ``graded_fill``);
    otherwise all K layers are stretched by one factor.
    """
    if gap <= 0.0:
        return np.zeros(1)
    n_grow = int(np.ceil(np.log(ratio) / np.log(growth))) + 1 if ratio > 1 else 0
    n_max = n_band + n_grow + int(np.ceil(smooth)) + int(np.ceil(gap / (ratio * dx_min))) + 2
    t = nominal_thickness(n_max, dx_min=dx_min, ratio=ratio, growth=growth, n_band=n_band, smooth=smooth)
    c = np.concatenate([[0.0], np.cumsum(t)])
    k = int(np.argmin(np.abs(np.log(gap / c[1:])))) + 1
    t = t[:k]
    far = t >= ratio * dx_min * (1 - 1e-12)
    if ratio > 1 and far.sum() > 0:
        f_far = 1.0 + (gap - c[k]) / t[far].sum()
        if abs(f_far - 1.0) <= FAR_STRETCH:
            t = np.where(far, t * f_far, t)
            c = np.concatenate([[0.0], np.cumsum(t)])
            c[-1] = gap
            return c
    return c[: k + 1] * (gap / c[k])
