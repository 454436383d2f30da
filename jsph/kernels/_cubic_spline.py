"""M4 cubic B-spline (Monaghan & Lattanzio 1985), support 2h.

f(q) = 1 - 3/2 q^2 + 3/4 q^3      (0 <= q < 1)
     = 1/4 (2 - q)^3               (1 <= q < 2)
     = 0                           (q >= 2)
sigma_1 = 2/3, sigma_2 = 10/(7 pi), sigma_3 = 1/pi.
With h = 1.23 dx a 2D lattice particle has ~21 neighbours inside r < 2h (Shi et al. 2017).
"""

from __future__ import annotations

import math
from typing import ClassVar

import jax.numpy as jnp

from ._base import AbstractKernel


class CubicSpline(AbstractKernel):
    support: ClassVar[float] = 2.0
    default_h_ratio: ClassVar[float] = 1.23

    def _f(self, q):
        q1 = jnp.clip(1.0 - q, 0.0)
        q2 = jnp.clip(2.0 - q, 0.0)
        return 0.25 * q2**3 - q1**3

    def _df(self, q):
        q1 = jnp.clip(1.0 - q, 0.0)
        q2 = jnp.clip(2.0 - q, 0.0)
        return -0.75 * q2**2 + 3.0 * q1**2

    def _sigma(self, dim: int) -> float:
        return {1: 2.0 / 3.0, 2: 10.0 / (7.0 * math.pi), 3: 1.0 / math.pi}[dim]
