"""Abstract smoothing kernel.

A kernel is W(r, h) = sigma_d / h^d * f(q), q = r / h, with compact support q < `support`.
Concrete kernels implement the dimensionless shape f(q), its derivative f'(q) and the
normalisation sigma_d for d = 1, 2, 3. Everything is elementwise, so ``r`` and ``h`` may have
any (broadcastable) shape, and gradients are safe at r = 0 and at the support edge.
"""

from __future__ import annotations

import abc

import equinox as eqx
import jax.numpy as jnp


class AbstractKernel(eqx.Module):
    """W(r, h) with support ``support * h``; `dim` is passed per call (1, 2 or 3)."""

    support: eqx.AbstractClassVar[float]
    #: h / dx giving ~21 neighbours in 2D for the cubic spline (Shi et al. 2017: h = 1.23 dx);
    #: the other kernels scale it so that the support radius kappa*h covers the same area.
    default_h_ratio: eqx.AbstractClassVar[float]

    @abc.abstractmethod
    def _f(self, q):
        """Dimensionless shape f(q) (zero for q >= support)."""

    @abc.abstractmethod
    def _df(self, q):
        """df/dq (zero for q >= support and at q = 0)."""

    @abc.abstractmethod
    def _sigma(self, dim: int) -> float:
        """Normalisation so that the integral of W over R^dim is 1."""

    def w(self, r, h, dim: int):
        """Kernel value W(r, h) = sigma_d h^-d f(r/h). Shapes broadcast; returns r's shape."""
        q = r / h
        return self._sigma(dim) / h**dim * self._f(q)

    def dw_dr(self, r, h, dim: int):
        """Radial derivative dW/dr = sigma_d h^-(d+1) f'(r/h)."""
        q = r / h
        return self._sigma(dim) / h ** (dim + 1) * self._df(q)

    def dw_dh(self, r, h, dim: int):
        """dW/dh = -sigma_d h^-(d+1) (d f(q) + q f'(q)) (used by adaptive-h grad-h terms)."""
        q = r / h
        return -self._sigma(dim) / h ** (dim + 1) * (dim * self._f(q) + q * self._df(q))

    def grad_w(self, dx, r, h, dim: int):
        """grad_i W_ij = dW/dr * x_ij / r_ij, shape ``dx.shape``; exactly 0 at r = 0.

        ``dx`` is x_i - x_j with shape [..., dim], ``r`` = |dx| with shape [...].
        The double ``where`` keeps the gradient finite for coincident points.
        """
        safe_r = jnp.where(r > 0, r, 1.0)
        factor = jnp.where(r > 0, self.dw_dr(r, h, dim) / safe_r, 0.0)
        return factor[..., None] * dx
