"""The 2D cubic spline W and grad_i W_ij written out in NumPy for the brute-force tests (an independent
implementation of ``jsph.kernels``' cubic spline: Monaghan 1992, sigma = 10 / (7 pi h^2), support 2h)."""

from __future__ import annotations

import math

import numpy as np


def cubic_w(r, h):
    q = r / h
    s = 10 / (7 * math.pi * h * h)
    return s * np.where(q < 1, 1 - 1.5 * q**2 + 0.75 * q**3, np.where(q < 2, 0.25 * (2 - q) ** 3, 0.0))


def cubic_grad(xij, h):
    """grad_i W(|x_ij|, h) for one pair, x_ij = x_i - x_j [2]."""
    r = np.linalg.norm(xij)
    if r == 0:
        return np.zeros(2)
    q = r / h
    s = 10 / (7 * math.pi * h * h)
    dw = s / h * (-3 * q + 2.25 * q**2 if q < 1 else (-0.75 * (2 - q) ** 2 if q < 2 else 0.0))
    return dw * xij / r
