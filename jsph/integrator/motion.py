"""Prescribed motion of wall blocks (moving walls of the Adami et al. 2012 boundary).

A motion moves the rows of one wall block of the layout rigidly by a translation d(t) and gives
them the velocity u(t) and acceleration a(t) = du/dt; the wall BC then uses (g - a_w) in the wall
pressure and u(t) in the ghost velocity. A wall block without a motion stays where it is with
the velocity it was built with (a lid may slide tangentially without moving: ``SlidingWall``).

    PrescribedMotion("piston", oscillation(amplitude=(0.01, 0.0), omega=6.0))
    SlidingWall("lid", velocity=(1.0, 0.0))
"""

from __future__ import annotations

import abc
from typing import Callable

import equinox as eqx
import jax.numpy as jnp


class AbstractMotion(eqx.Module):
    """Motion of the wall block ``block``: ``kinematics(t) -> (d(t) [d], u(t) [d], a(t) [d])``."""

    block: eqx.AbstractVar[str]

    @abc.abstractmethod
    def kinematics(self, t):
        ...

    @property
    def moves(self) -> bool:
        """False if d(t) is identically zero (the rows keep their positions)."""
        return True

    def apply(self, layout, particles, acceleration, t0, t1):
        """Rows of the block moved from t0 to t1: (particles, acceleration [N, d])."""
        block = layout.block(self.block)
        if block.kind == 0:
            raise ValueError(f"motion: block {self.block!r} is a fluid block; motions move wall or body blocks")
        rows = block.rows
        d0, _, _ = self.kinematics(t0)
        d1, u1, a1 = self.kinematics(t1)
        x = particles.position
        if self.moves:
            x = x.at[rows].add((d1 - d0).astype(x.dtype))
        v = particles.velocity.at[rows].set(jnp.broadcast_to(u1, (rows.stop - rows.start, x.shape[1])).astype(x.dtype))
        acc = acceleration.at[rows].set(jnp.broadcast_to(a1, v[rows].shape).astype(x.dtype))
        return eqx.tree_at(lambda p: (p.position, p.velocity), particles, (x, v)), acc


class PrescribedMotion(AbstractMotion):
    """d(t), u(t), a(t) from ``trajectory(t) -> (d, u, a)`` (a static, jittable function of t)."""

    block: str = eqx.field(static=True)
    trajectory: Callable = eqx.field(static=True)

    def kinematics(self, t):
        d, u, a = self.trajectory(t)
        return jnp.asarray(d), jnp.asarray(u), jnp.asarray(a)


class SlidingWall(AbstractMotion):
    """A wall that stays in place but moves tangentially with the constant ``velocity`` (a lid)."""

    block: str = eqx.field(static=True)
    velocity: tuple = eqx.field(static=True)

    @property
    def moves(self) -> bool:
        return False

    def kinematics(self, t):
        u = jnp.asarray(self.velocity)
        return jnp.zeros_like(u), u, jnp.zeros_like(u)


class ConstantVelocity(eqx.Module):
    """Trajectory d = u t, u, a = 0 (a wall or piston moving at constant speed); compares by value, so a
    rebuilt scene does not recompile."""

    velocity: tuple = eqx.field(static=True, converter=lambda v: tuple(float(c) for c in v))

    def __call__(self, t):
        u = jnp.asarray(self.velocity)
        return u * t, u, jnp.zeros_like(u)


class Oscillation(eqx.Module):
    """Trajectory d = A sin(omega t), u = A omega cos(omega t), a = -A omega^2 sin(omega t)."""

    amplitude: tuple = eqx.field(static=True, converter=lambda v: tuple(float(c) for c in v))
    omega: float = eqx.field(static=True, converter=float)

    def __call__(self, t):
        a, w = jnp.asarray(self.amplitude), self.omega
        return a * jnp.sin(w * t), a * w * jnp.cos(w * t), -a * w**2 * jnp.sin(w * t)


def constant_velocity(velocity) -> ConstantVelocity:
    return ConstantVelocity(velocity)


def oscillation(amplitude, omega: float) -> Oscillation:
    return Oscillation(amplitude, omega)
