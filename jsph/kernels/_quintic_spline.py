"""M6 quintic spline (Morris et al. 1997), support 3h.

f(q) = (3-q)^5 - 6 (2-q)^5 + 15 (1-q)^5, each bracket taken only where positive.
sigma_1 = 1/120, sigma_2 = 7/(478 pi), sigma_3 = 1/(120 pi) (the often-quoted 3/(359 pi) is a misprint:
4 pi int f(q) q^2 dq = 120 pi).
default_h_ratio = 1.23 * 2/3 so that the support radius 3h equals the cubic spline's 2h at 1.23 dx.
"""

from __future__ import annotations

import math
from typing import ClassVar

import jax.numpy as jnp

from ._base import AbstractKernel


class QuinticSpline(AbstractKernel):
    support: ClassVar[float] = 3.0
    default_h_ratio: ClassVar[float] = 0.82

    def _f(self, q):
        q1, q2, q3 = (jnp.clip(k - q, 0.0) for k in (1.0, 2.0, 3.0))
        return q3**5 - 6.0 * q2**5 + 15.0 * q1**5

    def _df(self, q):
        q1, q2, q3 = (jnp.clip(k - q, 0.0) for k in (1.0, 2.0, 3.0))
        return -5.0 * q3**4 + 30.0 * q2**4 - 75.0 * q1**4

    def _sigma(self, dim: int) -> float:
        return {1: 1.0 / 120.0, 2: 7.0 / (478.0 * math.pi), 3: 1.0 / (120.0 * math.pi)}[dim]
