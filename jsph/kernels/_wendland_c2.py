"""Wendland C2 kernel (Wendland 1995; Dehnen & Aly 2012 normalisation), support 2h.

f(q) = (1 - q/2)^4 (2 q + 1)   (0 <= q < 2), 0 beyond (2D/3D form).
sigma_2 = 7/(4 pi), sigma_3 = 21/(16 pi). (The 1D C2 kernel has another shape; it is not provided.)
"""

from __future__ import annotations

import math
from typing import ClassVar

import jax.numpy as jnp

from ._base import AbstractKernel


class WendlandC2(AbstractKernel):
    support: ClassVar[float] = 2.0
    default_h_ratio: ClassVar[float] = 1.23

    def _f(self, q):
        t = jnp.clip(1.0 - 0.5 * q, 0.0)
        return t**4 * (2.0 * q + 1.0)

    def _df(self, q):
        t = jnp.clip(1.0 - 0.5 * q, 0.0)
        return -5.0 * q * t**3

    def _sigma(self, dim: int) -> float:
        if dim not in (2, 3):
            raise ValueError(f"WendlandC2: dim must be 2 or 3, got {dim}")
        return {2: 7.0 / (4.0 * math.pi), 3: 21.0 / (16.0 * math.pi)}[dim]
