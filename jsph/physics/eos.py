"""Equations of state.

Tait (Monaghan 1994; Batchelor 1967): p = B [(rho/rho0)^gamma - 1] + p_b, B = rho0 c0^2 / gamma,
sound speed c = c0 (rho/rho0)^((gamma-1)/2), inverse rho = rho0 [(p - p_b)/B + 1]^(1/gamma).
All functions are elementwise; parameters broadcast per particle (per-material arrays indexed
by ``material``).
"""

from __future__ import annotations

import equinox as eqx
import jax.numpy as jnp


class Tait(eqx.Module):
    def pressure(self, rho, rho0, c0, gamma, p_b=0.0):
        return rho0 * c0**2 / gamma * ((rho / rho0) ** gamma - 1.0) + p_b

    def density(self, p, rho0, c0, gamma, p_b=0.0):
        base = jnp.maximum((p - p_b) * gamma / (rho0 * c0**2) + 1.0, 1e-6)
        return rho0 * base ** (1.0 / gamma)

    def sound_speed(self, rho, rho0, c0, gamma):
        return c0 * (rho / rho0) ** (0.5 * (gamma - 1.0))
