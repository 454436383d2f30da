"""Physical parameters: a pytree of array leaves, so calibration is ``jax.grad(loss)(params)``.

Per-material quantities are arrays of shape [M] indexed by ``Particles.material`` (M = 1 for
single-phase scenes; water/air scenes set M = 2), so multiphase needs no new fields.
"""

from __future__ import annotations

import equinox as eqx
import jax.numpy as jnp


class Params(eqx.Module):
    """Array leaves (all differentiable).

    h_ratio: h / spacing (1.23 for the cubic spline, Shi et al. 2017); a scalar, or [2] = (fine, coarse)
        for graded models, interpolated log-linearly in the spacing (physics/smoothing_length.h_ratio_field).
    alpha, beta: Monaghan artificial viscosity coefficients (Monaghan 1992); scalars.
    c0 [M]: reference sound speed. rho0 [M]: reference density. gamma [M]: Tait exponent.
    viscosity [M]: dynamic viscosity mu (Morris et al. 1997 laminar term; 0 disables it).
    background_pressure [M]: added to the Tait pressure (0 for free-surface flow).
    gravity [d]: body acceleration. delta: delta-SPH density diffusion coefficient (0 = off).
    surface_tension: sigma (reserved for the multiphase scheme).
    shifting: particle-shifting Mach number Ma = U_ref / c0 (Sun et al. 2017: C = CFL Ma with CFL = c0 dt / h;
        physics/shifting.py; used if the scheme shifts).

    Rigid bodies (B = number of bodies; B = 0 for scenes without bodies; ``jsph/bodies.py`` for the frames):
    body_mass [B] (kg, per unit width in 2D); body_inertia [B, 1, 1] (2D) or [B, 3, 3] (3D, body frame, about
    the centre of mass); body_velocity [B, d] and body_angular_velocity [B, 1 | 3] at t = 0 (for a fixed degree
    of freedom: its prescribed constant velocity); body_orientation [B, 1 | 4] at t = 0 (angle, or a quaternion
    (w, x, y, z), normalised where it is used, so any non-zero value is valid). The integrator starts the bodies
    from these leaves (``RigidBodies.start``), so gradients and batches reach them like any other parameter.
    """

    h_ratio: jnp.ndarray
    alpha: jnp.ndarray
    beta: jnp.ndarray
    c0: jnp.ndarray
    rho0: jnp.ndarray
    gamma: jnp.ndarray
    viscosity: jnp.ndarray
    background_pressure: jnp.ndarray
    gravity: jnp.ndarray
    delta: jnp.ndarray
    surface_tension: jnp.ndarray
    shifting: jnp.ndarray
    body_mass: jnp.ndarray
    body_inertia: jnp.ndarray
    body_velocity: jnp.ndarray
    body_angular_velocity: jnp.ndarray
    body_orientation: jnp.ndarray

    @classmethod
    def create(cls, *, dim: int, h_ratio=1.23, alpha=0.0, beta=0.0, c0=10.0, rho0=1000.0, gamma=7.0,
               viscosity=0.0, background_pressure=0.0, gravity=None, delta=0.0, surface_tension=0.0, shifting=0.0,
               bodies=None, dtype=jnp.float32) -> "Params":
        """``bodies``: a ``jsph.bodies.Bodies`` whose mass, inertia, velocities and orientation become the body
        leaves (default: none, B = 0)."""
        mat = lambda v: jnp.atleast_1d(jnp.asarray(v, dtype))  # noqa: E731
        scal = lambda v: jnp.asarray(v, dtype)  # noqa: E731
        gravity = jnp.zeros(dim, dtype) if gravity is None else jnp.asarray(gravity, dtype)
        if gravity.shape != (dim,):
            raise ValueError(f"gravity: expected {dim} components, got shape {gravity.shape}")
        return cls(h_ratio=scal(h_ratio), alpha=scal(alpha), beta=scal(beta), c0=mat(c0), rho0=mat(rho0),
                   gamma=mat(gamma), viscosity=mat(viscosity), background_pressure=mat(background_pressure),
                   gravity=gravity, delta=scal(delta), surface_tension=scal(surface_tension),
                   shifting=scal(shifting), **body_leaves(bodies, dim, dtype))

    def astype(self, dtype) -> "Params":
        import jax

        return jax.tree_util.tree_map(lambda x: x.astype(dtype), self)


BODY_LEAVES = ("body_mass", "body_inertia", "body_velocity", "body_angular_velocity", "body_orientation")


def body_leaves(bodies, dim: int, dtype) -> dict:
    """The Params body leaves from a ``Bodies`` (or zero-length ones for ``None``)."""
    if bodies is None:  # zero bodies (shapes as jsph.bodies.Bodies.empty, without importing it: layer 0)
        r, n_or, n_om = (1, 1, 1) if dim == 2 else (3, 4, 3)
        shapes = {"body_mass": (0,), "body_inertia": (0, r, r), "body_velocity": (0, dim),
                  "body_angular_velocity": (0, n_om), "body_orientation": (0, n_or)}
        return {k: jnp.zeros(shapes[k], dtype) for k in BODY_LEAVES}
    return {k: jnp.asarray(getattr(bodies, k[len("body_"):]), dtype) for k in BODY_LEAVES}
