"""Rigid bodies of a scene (host side): a 2D polygon of dummy particles with mass properties and motion mode.

``SceneBuilder.body(vertices, mass=..., velocity=..., free=...)`` adds one; the builder orders the rows
[fluid | walls | bodies] (``Particles.kind`` BODY, one layout block per body named "body0", "body1", ...)
and hands the integrator a ``RigidBodies`` (``integrator/rigid.py``) holding their initial state.

Motion modes through ``free`` (x, y, rotation): (1, 1, 1) free 3-DOF, (0, 1, 0) a body that may only
move vertically (the free-falling wedge of Yettou et al. 2006), (0, 0, 0) a prescribed constant
velocity (``velocity``, ``angular_velocity``; e.g. a wedge entering at constant speed).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from ..geometry import polygon_contains, polygon_distance, polygon_layers, polygon_properties


@dataclasses.dataclass
class BodyPart:
    """One rigid body: its dummy particles (position [n, 2], spacing [n]), material, polygon (world frame at
    t = 0), mass, inertia about the centre of mass, centre of mass [2], velocity [2], angular velocity,
    free [3], name of its layout block."""

    position: np.ndarray
    spacing: np.ndarray
    material: int
    polygon: np.ndarray
    mass: float
    inertia: float
    com: np.ndarray
    velocity: np.ndarray
    angular_velocity: float
    free: np.ndarray
    name: str
    dx_nominal: float

    def overlaps(self, x: np.ndarray, spacing: np.ndarray) -> np.ndarray:
        """bool [N]: fluid particle inside the body or closer than half its spacing to the surface."""
        return polygon_contains(self.polygon, x) | (polygon_distance(self.polygon, x) < 0.5 * spacing)


def make_body(vertices, *, dx: float, layers: int, mass: float, inertia=None, com=None, velocity=(0.0, 0.0),
              angular_velocity: float = 0.0, free=(1, 1, 1), material: int = 0, name: str = "body0") -> BodyPart:
    """A polygon body (see the module docstring); ``inertia`` defaults to a uniform plate of ``mass``
    (mass * J / area), ``com`` to the polygon's centroid."""
    mass = float(mass)
    if not (math.isfinite(mass) and mass > 0):
        raise ValueError(f"mass: {mass!r} is out of range; valid: mass > 0 (kg, per unit width in 2D)")
    area, centroid, j = polygon_properties(vertices)
    inertia = mass * j / area if inertia is None else float(inertia)
    if not (math.isfinite(inertia) and inertia > 0):
        raise ValueError(f"inertia: {inertia!r} is out of range; valid: inertia > 0 (kg m^2)")
    com = centroid if com is None else np.asarray(com, np.float64).reshape(2)
    velocity = np.asarray(velocity, np.float64).reshape(-1)
    if velocity.shape != (2,) or not np.all(np.isfinite(velocity)):
        raise ValueError(f"velocity: expected 2 finite components, got {velocity.tolist()}")
    free = np.asarray(free, np.float64).reshape(-1)
    if free.shape != (3,) or not np.all((free == 0) | (free == 1)):
        raise ValueError(f"free: expected 3 flags (x, y, rotation) of 0 or 1, got {free.tolist()}")
    x = polygon_layers(vertices, dx, layers)
    return BodyPart(x, np.full(len(x), dx), material, np.asarray(vertices, np.float64).reshape(-1, 2), mass,
                    inertia, com, velocity, float(angular_velocity), free, name, dx)


def rigid_bodies(parts: list[BodyPart], dtype):
    """The integrator's ``RigidBodies`` for the scene's bodies (rows in the order of ``parts``)."""
    from ..bodies import Bodies
    from ..integrator.rigid import RigidBodies

    offset = np.concatenate([p.position - p.com for p in parts])
    pb = np.concatenate([np.full(len(p.position), i) for i, p in enumerate(parts)])
    initial = Bodies.create(position=[p.com for p in parts], velocity=[p.velocity for p in parts],
                            mass=[p.mass for p in parts], inertia=[p.inertia for p in parts], offset=offset,
                            particle_body=pb, angular_velocity=[p.angular_velocity for p in parts],
                            free=[p.free for p in parts], dtype=dtype)
    shapes = tuple(tuple(map(tuple, (p.polygon - p.com).tolist())) for p in parts)
    return RigidBodies(initial, shapes=shapes)
