"""Rigid bodies in the KDK step: loads from the fluid, Newton-Euler equations, body particles placed rigidly.

``RigidBodies(initial)`` goes into a scene's ``motions``; it carries the bodies' initial state
(``jsph.bodies.Bodies``) and the KDK integrator calls it around the fluid's step:

    load      F_b = sum_{j in b} F_j (fluid on body particles, ``scheme.stages.BodyLoads``),
              T_b = sum_{j in b} r_j x F_j (about the centre of mass; r_j = x_j - X_b)
    accel.    A_b = free * (F_b / M_b + g + F_ext / M_b)
              2D: alpha_b = free * T_b / I_b;   3D: alpha_b = free * I_w^-1 (T_b - omega x I_w omega),
              I_w = R I_body R^T (Euler's equations in the world frame)
    kick      V^{n+1/2} = V^n + dt/2 A^n,  omega^{n+1/2} = omega^n + dt/2 alpha^n
    drift     X^{n+1} = X^n + dt V^{n+1/2},  q^{n+1} = rotate(q^n, omega^{n+1/2}, dt)
    place     body particles at X + R r0 with v = V + omega x r and a = A + alpha x r + omega x (omega x r)
              (the wall BC of Adami et al. 2012 uses a; the step's evaluation sees the lagged A^n)
    kick      V^{n+1} = V^{n+1/2} + dt/2 A^{n+1}  with A^{n+1} from the loads of the new evaluation
i.e. the same velocity-Verlet (kick-drift-kick) as the fluid. A fixed degree of freedom (``free`` = 0)
keeps its velocity: 0 holds it in place, a non-zero value is a prescribed constant velocity.
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp

from ..bodies import Bodies, cross, moment, rotate, rotation_matrix


class RigidBodies(eqx.Module):
    """The scene's rigid bodies: ``initial`` (Bodies at t = 0), ``gravity`` (bodies feel ``params.gravity``),
    ``external_force`` [B, d] (a constant user force, e.g. a spring's preload; default 0)."""

    initial: Bodies
    gravity: bool = eqx.field(static=True, default=True)
    external_force: jnp.ndarray | None = None
    shapes: tuple = eqx.field(static=True, default=())

    def penetrated(self, bodies: Bodies, fluid_position) -> int:
        """Fluid particles inside a body (host): ``shapes`` in the body frame, a 2D polygon (vertex tuples) or
        an inside test of body-frame points [N, d] -> bool [N]; 0 without shapes."""
        import numpy as np

        from ..geometry import polygon_contains

        x = np.asarray(fluid_position, np.float64)
        rot = np.asarray(rotation_matrix(bodies.orientation), np.float64)
        n = 0
        for k, shape in enumerate(self.shapes):
            local = (x - np.asarray(bodies.position[k], np.float64)) @ rot[k]  # R^T (x - X) for row vectors
            inside = shape(local) if callable(shape) else polygon_contains(np.asarray(shape), local)
            n += int(np.sum(inside))
        return n

    @property
    def block(self) -> str:
        return "bodies"

    def start(self, params) -> Bodies:
        """The bodies at t = 0: ``initial`` with the mass, inertia, velocities and orientation of ``params``
        (``Params.body_*`` leaves, so gradients and batches reach them; a 3D quaternion is normalised here).
        Params without body leaves (B = 0, e.g. built by hand) leave ``initial`` as it is."""
        from ..params import BODY_LEAVES

        b = self.initial
        n = params.body_mass.shape[0]
        if n == 0:
            return b
        if n != b.n:
            raise ValueError(f"params.body_mass: expected {b.n} value(s), one per body of the scene, got {n}")
        vals = {}
        for k in BODY_LEAVES:
            field = k[len("body_"):]
            leaf, ref = getattr(params, k), getattr(b, field)
            if leaf.shape != ref.shape:
                raise ValueError(f"params.{k}: expected shape {ref.shape}, got {leaf.shape}")
            vals[field] = leaf.astype(ref.dtype)
        if b.dim == 3:
            q = vals["orientation"]
            vals["orientation"] = q / jnp.linalg.norm(q, axis=-1, keepdims=True)
        names = tuple(vals)
        return eqx.tree_at(lambda x: tuple(getattr(x, f) for f in names), b, tuple(vals[f] for f in names))

    def loads(self, bodies: Bodies, particle_force, position):
        """(F [B, d], T [B, 1|3]) from the force on each body particle [n_body, d] at ``position``."""
        pb = bodies.particle_body
        r = position - bodies.position[pb]
        f = jax.ops.segment_sum(particle_force, pb, num_segments=bodies.n)
        t = jax.ops.segment_sum(moment(r, particle_force), pb, num_segments=bodies.n)
        return f, t

    def accelerations(self, bodies: Bodies, params):
        """(A [B, d], alpha [B, 1|3]) of every body from its stored loads (fixed degrees: 0)."""
        d = bodies.dim
        force = bodies.force
        if self.external_force is not None:
            force = force + self.external_force
        acc = force / bodies.mass[:, None]
        if self.gravity:
            acc = acc + params.gravity
        if d == 2:
            alpha = bodies.torque / bodies.inertia[:, 0, :]
        else:
            rot = rotation_matrix(bodies.orientation)
            inertia = rot @ bodies.inertia @ jnp.swapaxes(rot, 1, 2)
            w = bodies.angular_velocity
            gyro = jnp.cross(w, jnp.einsum("bij,bj->bi", inertia, w))
            # fixed rotation axes: solve the free block only, (F I F + 1 - F) alpha = F (T - gyro), F = diag(free)
            fr = bodies.free[:, d:]
            eye = jnp.eye(3, dtype=inertia.dtype)
            lhs = fr[:, :, None] * inertia * fr[:, None, :] + eye * (1.0 - fr)[:, None, :]
            alpha = jnp.linalg.solve(lhs, (fr * (bodies.torque - gyro))[..., None])[..., 0]
            return acc * bodies.free[:, :d], alpha
        return acc * bodies.free[:, :d], alpha * bodies.free[:, d:]

    def kick(self, bodies: Bodies, dt, params) -> Bodies:
        acc, alpha = self.accelerations(bodies, params)
        return eqx.tree_at(lambda b: (b.velocity, b.angular_velocity), bodies,
                           (bodies.velocity + 0.5 * dt * acc, bodies.angular_velocity + 0.5 * dt * alpha))

    def drift(self, bodies: Bodies, dt) -> Bodies:
        return eqx.tree_at(lambda b: (b.position, b.orientation), bodies,
                           (bodies.position + dt * bodies.velocity, rotate(bodies.orientation,
                                                                           bodies.angular_velocity, dt)))

    def place(self, layout, bodies: Bodies, particles, acceleration, params):
        """Body rows at their rigid positions with the rigid velocity and acceleration."""
        rows = layout.bodies
        pb = bodies.particle_body
        rot = rotation_matrix(bodies.orientation)[pb]
        r = jnp.einsum("nij,nj->ni", rot, bodies.offset)
        w = bodies.angular_velocity[pb]
        acc_b, alpha_b = self.accelerations(bodies, params)
        dtype = particles.position.dtype
        x = (bodies.position[pb] + r).astype(dtype)
        v = (bodies.velocity[pb] + cross(w, r)).astype(dtype)
        a = (acc_b[pb] + cross(alpha_b[pb], r) + cross(w, cross(w, r))).astype(dtype)
        p = eqx.tree_at(lambda q: (q.position, q.velocity), particles,
                        (particles.position.at[rows].set(x), particles.velocity.at[rows].set(v)))
        return p, acceleration.at[rows].set(a)

    def with_loads(self, bodies: Bodies, particle_force, position) -> Bodies:
        f, t = self.loads(bodies, particle_force, position)
        return eqx.tree_at(lambda b: (b.force, b.torque), bodies, (f.astype(bodies.force.dtype),
                                                                  t.astype(bodies.torque.dtype)))


def rigid_of(motions) -> RigidBodies | None:
    """The RigidBodies entry of a scene's motions (at most one), or None."""
    found = [m for m in motions if isinstance(m, RigidBodies)]
    if len(found) > 1:
        raise ValueError("motions: give one RigidBodies (it holds every body of the scene)")
    return found[0] if found else None
