"""Quiet start: relax a scene at rest onto the discrete equilibrium of its own scheme.

    scene = settle(scene)                    # the scene's fluid, damped in place
    scene = settle(scene, like=held)         # relaxed in another scene with the same fluid rows (e.g. a
                                             # dam-break column behind a gate), copied into ``scene``

A fluid at rest built from the continuum hydrostatic state is not at rest under the discrete operators:
on a lattice at h = 1.23 dx the cubic spline's first moment sum_j V_j x_ij d_y W_ij is 0.9968 instead of 1
(the pressure gradient is 0.3 % weak), the density of a weakly compressible fluid in balance follows
dp/dy = -rho g rather than the -rho0 g of p = rho0 g (H - y), and the wall and free-surface rows see
truncated supports. Released, such a state falls onto the discrete balance and rings: the hydrostatic tank
at H/30 showed a 2.8 % pressure error at t = 0.06 s and a slow +-1 % oscillation for over a second
(docs/validation.md, "Quiet start").

``settle`` runs the scene's scheme with ``scheme.stages.VelocityDamping`` added (dv/dt -= rate v: dynamic
relaxation) for ``duration`` and returns a copy of the scene whose fluid rows start from the relaxed
positions, densities and pressures, at rest, at t = 0 (walls, masses and everything else unchanged). The
defaults damp the slowest acoustic mode of the fluid, the quarter-wave standing mode of its vertical extent
L with omega = c0 pi / (2 L): rate = omega, duration = 20 / omega (the residual velocity is then below
1e-4 sqrt(g L) in the hydrostatic tank). The relaxation is a host-side preparation step; a rollout from the
returned scene is differentiable with respect to its particles as usual (the settling itself is not
part of the gradient).
"""

from __future__ import annotations

import dataclasses
import math

import equinox as eqx
import jax.numpy as jnp
import numpy as np


def settle(scene, *, duration: float | None = None, rate: float | None = None, like=None):
    """A copy of ``scene`` whose fluid starts from the damped equilibrium of its scheme (see the module doc).

    duration  relaxation time [s] (default 20 / omega); rate  damping rate [1/s] (default omega, with
    omega = c0 pi / (2 L), L the fluid's extent along gravity); like  the scene to relax in (default
    ``scene``): same fluid rows (count, masses, materials), e.g. the same fluid held by an extra wall.
    """
    from ..integrator import FixedStep
    from ..scheme.stages import VelocityDamping
    from .rollout import rollout

    host = scene if like is None else like
    nf = scene.scheme.n_fluid
    if like is not None:
        _check_like(scene, like)
    _check_at_rest(host)
    omega = _slowest_acoustic(host)
    rate = omega if rate is None else float(rate)
    duration = 20.0 / omega if duration is None else float(duration)
    if not (math.isfinite(rate) and rate > 0):
        raise ValueError(f"rate: the damping rate must be finite and > 0 [1/s], got {rate}")
    if not (math.isfinite(duration) and duration > 0):
        raise ValueError(f"duration: the relaxation time must be finite and > 0 [s], got {duration}")
    dt = float(host.dt)
    if rate * dt > 0.5:  # explicit damping: keep it far from the rate dt < 2 stability limit
        raise ValueError(f"rate: {rate:.4g} 1/s is too high for the scene's time step {dt:.3g} s; "
                         f"valid: rate <= {0.5 / dt:.4g}")
    damped = eqx.tree_at(lambda s: s.stages, host.scheme, host.scheme.stages + (VelocityDamping(rate),))
    relax = dataclasses.replace(host, scheme=damped)
    # the scene's reference step, fixed: the relaxation lasts ``duration`` and rate * dt is what was checked
    out = rollout(relax, n_steps=max(1, math.ceil(duration / dt)), time_step=FixedStep(dt))  # RolloutError if bad
    fin, p = out.final, scene.particles
    rows = slice(0, nf)
    new = eqx.tree_at(
        lambda q: (q.position, q.velocity, q.density, q.pressure, q.h),
        p,
        (p.position.at[rows].set(fin.position[rows]), p.velocity.at[rows].set(0.0),
         p.density.at[rows].set(fin.density[rows]), p.pressure.at[rows].set(fin.pressure[rows]),
         p.h.at[rows].set(fin.h[rows])),
    )
    return dataclasses.replace(scene, particles=new)


def _slowest_acoustic(scene) -> float:
    """omega = c0 pi / (2 L) [1/s]: the quarter-wave mode of the fluid's extent L along gravity (the
    largest extent without gravity), c0 the largest sound speed of the materials."""
    p, nf = scene.particles, scene.scheme.n_fluid
    x = np.asarray(p.position[:nf], np.float64)
    g = np.asarray(scene.params.gravity, np.float64)
    spacing = float(np.max(np.asarray(p.spacing[:nf])))
    if np.linalg.norm(g) > 0:
        along = x @ (g / np.linalg.norm(g))
        extent = float(along.max() - along.min()) + spacing
    else:
        extent = float(np.max(x.max(axis=0) - x.min(axis=0))) + spacing
    c0 = float(np.max(np.asarray(scene.params.c0)))
    return c0 * math.pi / (2.0 * extent)


def _check_at_rest(scene):
    """A quiet start relaxes a fluid at rest among still walls: no prescribed motions, no rigid bodies."""
    if scene.motions:
        raise ValueError(f"scene: settle needs still walls, {scene.name!r} has prescribed motions or rigid bodies; "
                         "valid: a scene at rest (relax a copy without them and pass it as like=)")
    nf = scene.scheme.n_fluid
    if bool(jnp.any(scene.particles.velocity[:nf] != 0)):
        raise ValueError(f"scene: settle needs a fluid at rest, {scene.name!r} starts moving; valid: zero initial "
                         "fluid velocity")


def _check_like(scene, like):
    nf = scene.scheme.n_fluid
    if like.scheme.n_fluid != nf:
        raise ValueError(f"like: the relaxing scene has {like.scheme.n_fluid} fluid particles, the scene {nf}; "
                         "valid: the same fluid rows")
    a, b = scene.particles, like.particles
    same = (np.array_equal(np.asarray(a.mass[:nf]), np.asarray(b.mass[:nf]))
            and np.array_equal(np.asarray(a.material[:nf]), np.asarray(b.material[:nf])))
    if not same:
        raise ValueError("like: the relaxing scene's fluid rows differ in mass or material; valid: the same fluid rows")
    if not bool(jnp.all(a.position[:nf] == b.position[:nf])):
        raise ValueError("like: the relaxing scene's fluid starts elsewhere; valid: the same initial fluid positions")
