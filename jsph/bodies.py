"""Rigid bodies carried in the simulation state (a pytree; empty for scenes without bodies).

Body particles are the rows of ``Layout.bodies``; each belongs to one body (``particle_body``)
and keeps its body-frame offset from the body's centre of mass (``offset``, at orientation 0).
The rigid-body updater of the integrator (``integrator/rigid.py``) moves them; without bodies every
array has a zero-length body axis, so the state has one structure for every scene.

Orientation: an angle [B, 1] in 2D, a unit quaternion (w, x, y, z) [B, 4] in 3D; angular velocity
[B, 1] in 2D (about z), [B, 3] in 3D (world frame); inertia [B, 1, 1] in 2D, [B, 3, 3] in 3D (body
frame, about the centre of mass). ``force`` [B, d] and ``torque`` [B, 1 | 3] are the hydrodynamic
loads of the last evaluation (about the centre of mass); ``free`` [B, d + 1 | d + 3] is 1 for a free
degree of freedom (x, y[, z], rotation...) and 0 for a fixed one: a fixed degree keeps its velocity
(prescribed constant velocity; 0 = held in place).

Kinematics of body particle j of body b (r_j = R(q_b) offset_j):
    x_j = X_b + r_j,   v_j = V_b + omega_b x r_j,   a_j = A_b + alpha_b x r_j + omega_b x (omega_b x r_j)
"""

from __future__ import annotations

import equinox as eqx
import jax.numpy as jnp
import numpy as np

from .checks import spd


def rotation_dofs(dim: int) -> tuple[int, int]:
    """(orientation size, angular-velocity size) for 2D or 3D."""
    return (1, 1) if dim == 2 else (4, 3)


class Bodies(eqx.Module):
    """B rigid bodies (see the module docstring for every field's shape)."""

    position: jnp.ndarray
    velocity: jnp.ndarray
    orientation: jnp.ndarray
    angular_velocity: jnp.ndarray
    mass: jnp.ndarray
    inertia: jnp.ndarray
    offset: jnp.ndarray
    particle_body: jnp.ndarray
    force: jnp.ndarray
    torque: jnp.ndarray
    free: jnp.ndarray

    @property
    def n(self) -> int:
        return self.position.shape[0]

    @property
    def dim(self) -> int:
        return self.position.shape[1]

    @classmethod
    def empty(cls, dim: int, dtype=jnp.float32) -> "Bodies":
        n_or, n_om = rotation_dofs(dim)
        n_in = 1 if dim == 2 else 3
        z = lambda *s: jnp.zeros(s, dtype)  # noqa: E731
        return cls(position=z(0, dim), velocity=z(0, dim), orientation=z(0, n_or), angular_velocity=z(0, n_om),
                   mass=z(0), inertia=z(0, n_in, n_in), offset=z(0, dim), particle_body=jnp.zeros(0, jnp.int32),
                   force=z(0, dim), torque=z(0, n_om), free=z(0, dim + n_om))

    @classmethod
    def create(cls, *, position, velocity, mass, inertia, offset, particle_body, orientation=None,
               angular_velocity=None, free=None, dtype=jnp.float32) -> "Bodies":
        """From host arrays (B bodies, n body particles); orientation defaults to 0 / the unit quaternion,
        angular velocity to 0, ``free`` to all degrees free. Values are checked (one-line errors)."""
        position = np.atleast_2d(np.asarray(position, np.float64))
        b, dim = position.shape
        if dim not in (2, 3):
            raise ValueError(f"position: bodies need 2 or 3 components, got shape {position.shape}")
        n_or, n_om = rotation_dofs(dim)
        n_in = 1 if dim == 2 else 3
        velocity = np.broadcast_to(np.asarray(velocity, np.float64), (b, dim))
        mass = np.broadcast_to(np.asarray(mass, np.float64), (b,))
        if not np.all(np.isfinite(mass) & (mass > 0)):
            raise ValueError(f"mass: must be finite and > 0, got {mass.tolist()}")
        inertia = np.asarray(inertia, np.float64)
        if inertia.size % b or inertia.size // b not in (1, n_in, n_in * n_in):
            raise ValueError(f"inertia: expected a scalar, {n_in} principal moments or a {n_in}x{n_in} matrix per "
                             f"body ({b} bodies), got shape {inertia.shape}")
        inertia = np.stack([inertia_matrix(v, n_in) for v in inertia.reshape(b, -1)])
        if orientation is None:
            orientation = np.zeros((b, 1)) if dim == 2 else np.tile([1.0, 0, 0, 0], (b, 1))
        orientation = np.asarray(orientation, np.float64)
        if orientation.size not in (n_or, b * n_or) or not np.all(np.isfinite(orientation)):
            raise ValueError(f"orientation: expected {n_or} finite value(s) per body "
                             f"({'an angle' if dim == 2 else 'a quaternion (w, x, y, z)'}), got shape {orientation.shape}")
        orientation = np.broadcast_to(orientation.reshape(-1, n_or), (b, n_or))
        if dim == 3:
            norm = np.linalg.norm(orientation, axis=1, keepdims=True)
            if np.any(norm == 0):
                raise ValueError("orientation: a quaternion of norm 0 is no rotation")
            orientation = orientation / norm
        omega = np.zeros((b, n_om)) if angular_velocity is None else angular_velocity
        omega = np.broadcast_to(np.asarray(omega, np.float64).reshape(-1, n_om), (b, n_om))
        free = np.ones((b, dim + n_om)) if free is None else np.asarray(free, np.float64)
        free = np.broadcast_to(free.reshape(-1, dim + n_om), (b, dim + n_om))
        if not np.all((free == 0) | (free == 1)):
            raise ValueError("free: must hold 0 (fixed) or 1 (free) per degree of freedom")
        offset = np.asarray(offset, np.float64).reshape(-1, dim)
        pb = np.asarray(particle_body, np.int32).reshape(-1)
        if len(pb) != len(offset) or (len(pb) and (pb.min() < 0 or pb.max() >= b)):
            raise ValueError(f"particle_body: expected {len(offset)} body indices in 0..{b - 1}")
        f = lambda a: jnp.asarray(a, dtype)  # noqa: E731
        return cls(position=f(position), velocity=f(velocity), orientation=f(orientation), angular_velocity=f(omega),
                   mass=f(mass), inertia=f(inertia), offset=f(offset), particle_body=jnp.asarray(pb),
                   force=jnp.zeros((b, dim), dtype), torque=jnp.zeros((b, n_om), dtype), free=f(free))


# -- rotations -------------------------------------------------------------------------------------

def rotation_matrix(orientation, xp=jnp):
    """[B, d, d] rotation matrices from angles [B, 1] (2D) or unit quaternions (w, x, y, z) [B, 4] (3D);
    ``xp=numpy`` for host arrays in float64 (scene building)."""
    if orientation.shape[-1] == 1:
        c, s = xp.cos(orientation[:, 0]), xp.sin(orientation[:, 0])
        return xp.stack([xp.stack([c, -s], -1), xp.stack([s, c], -1)], -2)
    w, x, y, z = (orientation[:, k] for k in range(4))
    return xp.stack([
        xp.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
        xp.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
        xp.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1)], -2)


def inertia_matrix(value, n_rot: int) -> np.ndarray:
    """One body's inertia about its centre of mass (body frame) as [n_rot, n_rot] from a scalar (isotropic),
    the n_rot principal moments or the matrix; finite, symmetric, positive definite (else ValueError)."""
    v = np.asarray(value, np.float64)
    m = (np.eye(n_rot) * float(v.ravel()[0]) if v.size == 1 else np.diag(v.ravel()) if v.size == n_rot
         else v.reshape(n_rot, n_rot) if v.size == n_rot * n_rot else None)
    if m is None or not spd(m):
        raise ValueError("inertia: a scalar, the principal moments or a symmetric positive-definite matrix "
                         "(kg m^2, about the centre of mass), per body")
    return m


def cross(omega, r):
    """omega x r: omega [.., 1] (2D, about z) or [.., 3] with r [.., d]."""
    if omega.shape[-1] == 1:
        return omega * jnp.stack([-r[..., 1], r[..., 0]], -1)
    return jnp.cross(omega, r)


def moment(r, f):
    """r x f as [.., 1] (2D: the z component) or [.., 3]."""
    if r.shape[-1] == 2:
        return (r[..., 0] * f[..., 1] - r[..., 1] * f[..., 0])[..., None]
    return jnp.cross(r, f)


def rotate(orientation, omega, dt):
    """Orientation after turning with angular velocity ``omega`` for ``dt`` (2D: angle + omega dt; 3D: the
    exact rotation exp(dt omega / 2) applied to the quaternion, renormalised)."""
    if orientation.shape[-1] == 1:
        return orientation + dt * omega
    sq = jnp.sum(omega * omega, axis=-1, keepdims=True)
    angle = jnp.where(sq > 0, jnp.sqrt(jnp.where(sq > 0, sq, 1.0)), 0.0) * dt  # double where: finite grads at 0
    safe = jnp.where(angle > 0, angle, 1.0)
    axis = jnp.where(angle > 0, omega * dt / safe, 0.0)
    dq = jnp.concatenate([jnp.cos(0.5 * angle), jnp.sin(0.5 * angle) * axis], -1)
    w1, v1 = dq[:, :1], dq[:, 1:]
    w2, v2 = orientation[:, :1], orientation[:, 1:]
    q = jnp.concatenate([w1 * w2 - jnp.sum(v1 * v2, -1, keepdims=True), w1 * v2 + w2 * v1 + jnp.cross(v1, v2)], -1)
    return q / jnp.linalg.norm(q, axis=-1, keepdims=True)
