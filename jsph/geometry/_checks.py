"""Input checks shared by the generators: clear ``ValueError``s naming the parameter and its valid range."""

from __future__ import annotations

import numpy as np


def check_box(lo, hi, *, where: str) -> tuple[np.ndarray, np.ndarray]:
    """``lo``, ``hi`` as float64 arrays of length 2 or 3 with ``hi > lo`` on every axis."""
    lo = np.atleast_1d(np.asarray(lo, np.float64))
    hi = np.atleast_1d(np.asarray(hi, np.float64))
    if lo.ndim != 1 or lo.shape != hi.shape or lo.size not in (2, 3):
        raise ValueError(
            f"{where}: lo and hi must be sequences of the same length 2 or 3, "
            f"got lo={lo.tolist()}, hi={hi.tolist()}"
        )
    if not (np.all(np.isfinite(lo)) and np.all(np.isfinite(hi))):
        raise ValueError(f"{where}: lo and hi must be finite, got lo={lo.tolist()}, hi={hi.tolist()}")
    if np.any(hi <= lo):
        raise ValueError(f"{where}: need lo < hi on every axis, got lo={lo.tolist()}, hi={hi.tolist()}")
    return lo, hi


def check_positive(value, name: str, *, where: str) -> float:
    """A finite float > 0."""
    v = float(value)
    if not (np.isfinite(v) and v > 0):
        raise ValueError(f"{where}: {name} must be a finite number > 0, got {value!r}")
    return v


def check_ratio(value, *, where: str) -> float:
    """The stretching ratio dx_max / dx_min, a finite float >= 1."""
    v = float(value)
    if not (np.isfinite(v) and v >= 1.0):
        raise ValueError(f"{where}: ratio = dx_max/dx_min must be >= 1 (1 = uniform), got {value!r}")
    return v


def check_growth(value, *, where: str) -> float:
    """The per-layer geometric growth factor, 1 < growth <= 2."""
    v = float(value)
    if not (np.isfinite(v) and 1.0 < v <= 2.0):
        raise ValueError(
            f"{where}: growth (spacing factor between neighbouring layers) must be in (1, 2], got {value!r}"
        )
    return v


def check_count(value, name: str, *, where: str, minimum: int = 1) -> int:
    """An integer >= ``minimum``."""
    if isinstance(value, bool) or int(value) != value or int(value) < minimum:
        raise ValueError(f"{where}: {name} must be an integer >= {minimum}, got {value!r}")
    return int(value)
