"""Rigid bodies of a scene (host side): dummy particles, mass properties, initial state and motion mode.

``SceneBuilder.body(vertices, ...)`` adds a 2D polygon (particles in rows along its edges);
``SceneBuilder.solid(inside, lo, hi, ...)`` adds a body given by an inside test in its own frame (2D or 3D;
a lattice shell ``layers`` deep below the surface). The builder orders the rows [fluid | walls | bodies]
(``Particles.kind`` BODY, one layout block per body named "body0", "body1", ...) and hands the integrator
a ``RigidBodies`` (``integrator/rigid.py``) holding their initial state.

Motion modes through ``free`` (x, y[, z], rotation(s)): all ones = free (3-DOF in 2D, 6-DOF in 3D), e.g.
(0, 1, 0) a 2D body that may only move vertically (the free-falling wedge of Yettou et al. 2006), all zeros a
prescribed constant velocity (``velocity``, ``angular_velocity``; e.g. a wedge entering at constant speed).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from ..bodies import inertia_matrix, rotation_matrix
from ..geometry import polygon_contains, polygon_distance, polygon_layers, polygon_properties
from ..geometry._solid import solid_shell


@dataclasses.dataclass
class BodyPart:
    """One rigid body: its dummy particles (world position [n, d] at t = 0, spacing [n]), body-frame offsets
    [n, d] from the centre of mass, material, mass, inertia (body frame, [1, 1] or [3, 3]), centre of mass
    [d], orientation (angle [1] or quaternion [4]), velocity [d], angular velocity [1 | 3], free flags,
    ``shape`` (2D: the polygon in the body frame; else an inside test of body-frame points), layout name."""

    position: np.ndarray
    spacing: np.ndarray
    offset: np.ndarray
    material: int
    mass: float
    inertia: np.ndarray
    com: np.ndarray
    orientation: np.ndarray
    velocity: np.ndarray
    angular_velocity: np.ndarray
    free: np.ndarray
    shape: object
    name: str
    dx_nominal: float

    def local(self, x: np.ndarray) -> np.ndarray:
        """World points at t = 0 in the body frame (relative to the centre of mass)."""
        return (x - self.com) @ _rotation(self.orientation)

    def inside(self, x: np.ndarray) -> np.ndarray:
        loc = self.local(x)
        return polygon_contains(self.shape, loc) if isinstance(self.shape, np.ndarray) else self.shape(loc)

    def overlaps(self, x: np.ndarray, spacing: np.ndarray) -> np.ndarray:
        """bool [N]: fluid particle inside the body or closer than half its spacing to the surface."""
        if isinstance(self.shape, np.ndarray):
            loc = self.local(x)
            return polygon_contains(self.shape, loc) | (polygon_distance(self.shape, loc) < 0.5 * spacing)
        out = self.inside(x)
        for d in np.eye(x.shape[1]):
            out |= self.inside(x + 0.5 * spacing[:, None] * d) | self.inside(x - 0.5 * spacing[:, None] * d)
        return out


def _rotation(orientation) -> np.ndarray:
    """The host (float64) rotation matrix of one body's angle [1] or quaternion [4]."""
    q = np.asarray(orientation, np.float64).reshape(1, -1)
    if q.shape[1] == 4:
        q = q / np.linalg.norm(q)
    return rotation_matrix(q, np)[0]


def _vector(name: str, value, n: int) -> np.ndarray:
    v = np.asarray(value, np.float64).reshape(-1)
    if v.shape != (n,) or not np.all(np.isfinite(v)):
        raise ValueError(f"{name}: expected {n} finite components, got {v.tolist()}")
    return v


def _motion(dim: int, mass, velocity, angular_velocity, free):
    mass = float(mass)
    if not (math.isfinite(mass) and mass > 0):
        raise ValueError(f"mass: {mass!r} is out of range; valid: mass > 0 (kg; per unit width in 2D)")
    n_om = 1 if dim == 2 else 3
    free = np.asarray(free, np.float64).reshape(-1)
    if free.shape != (dim + n_om,) or not np.all((free == 0) | (free == 1)):
        raise ValueError(f"free: expected {dim + n_om} flags (translations, rotations) of 0 or 1, got {free.tolist()}")
    return mass, _vector("velocity", velocity, dim), _vector("angular_velocity", angular_velocity, n_om), free


def make_body(vertices, *, dx: float, layers: int, mass: float, inertia=None, com=None, velocity=(0.0, 0.0),
              angular_velocity: float = 0.0, free=(1, 1, 1), material: int = 0, name: str = "body0") -> BodyPart:
    """A 2D polygon body; ``inertia`` defaults to a uniform plate of ``mass`` (mass * J / area), ``com`` to
    the polygon's centroid."""
    mass, velocity, omega, free = _motion(2, mass, velocity, angular_velocity, free)
    area, centroid, j = polygon_properties(vertices)
    com = centroid if com is None else _vector("com", com, 2)
    # a uniform plate about its centroid, moved to the centre of mass (parallel axes)
    inertia = mass * j / area + mass * float(np.sum((centroid - com) ** 2)) if inertia is None else float(inertia)
    if not (math.isfinite(inertia) and inertia > 0):
        raise ValueError(f"inertia: {inertia!r} is out of range; valid: inertia > 0 (kg m^2)")
    x = polygon_layers(vertices, dx, layers)
    if not len(x):
        raise ValueError(f"body: the polygon holds no particle at dx = {dx}; use a smaller dx or a larger body")
    poly = np.asarray(vertices, np.float64).reshape(-1, 2) - com
    return BodyPart(x, np.full(len(x), dx), x - com, material, mass, np.array([[inertia]]), com, np.zeros(1),
                    velocity, omega, free, poly, name, dx)


def make_solid(inside, lo, hi, *, dx: float, layers: int, mass: float, inertia, position, orientation=None,
               velocity=None, angular_velocity=None, free=None, material: int = 0, name: str = "body0") -> BodyPart:
    """A body given by ``inside(points [N, d]) -> bool [N]`` in its own frame, whose origin is the centre of
    mass, within the box [lo, hi] of that frame; placed with its centre of mass at ``position`` and turned by
    ``orientation`` (angle or quaternion (w, x, y, z))."""
    lo, hi = np.asarray(lo, np.float64).reshape(-1), np.asarray(hi, np.float64).reshape(-1)
    dim = lo.size
    if dim not in (2, 3) or hi.shape != lo.shape or not np.all(hi > lo):
        raise ValueError(f"solid: lo and hi must be 2 or 3 components with lo < hi, got {lo.tolist()}, {hi.tolist()}")
    n_om = 1 if dim == 2 else 3
    mass, velocity, omega, free = _motion(dim, mass, np.zeros(dim) if velocity is None else velocity,
                                          np.zeros(n_om) if angular_velocity is None else angular_velocity,
                                          np.ones(dim + n_om) if free is None else free)
    inertia = inertia_matrix(inertia, n_om)
    n_or = 1 if dim == 2 else 4
    orientation = (np.zeros(1) if dim == 2 else np.array([1.0, 0, 0, 0])) if orientation is None else \
        np.asarray(orientation, np.float64).reshape(-1)
    if orientation.size != n_or or not np.all(np.isfinite(orientation)) or not np.any(orientation):
        raise ValueError(f"orientation: expected {'an angle' if dim == 2 else 'a non-zero quaternion (w, x, y, z)'}, "
                         f"got {orientation.tolist()}")
    local = solid_shell(inside, lo, hi, dx, layers)
    com = _vector("position", position, dim)
    x = com + local @ _rotation(orientation).T
    return BodyPart(x, np.full(len(x), dx), local, material, mass, inertia, com, orientation, velocity, omega, free,
                    inside, name, dx)


class BodyMixin:
    """``SceneBuilder.body`` (2D polygon) and ``SceneBuilder.solid`` (an inside test, 2D or 3D)."""

    def _add_body(self, part: BodyPart) -> int:
        self.bodies.append(part)
        for f in self.fluids:
            f.keep(~part.overlaps(f.position, f.spacing))
        return len(self.bodies) - 1

    def body(self, vertices, *, mass: float, inertia: float | None = None, com=None, velocity=(0.0, 0.0),
             angular_velocity: float = 0.0, free=(1, 1, 1), material: int = 0) -> int:
        """A 2D rigid body: the polygon ``vertices`` of dummy particles (``layers`` rows along every edge), with
        ``mass`` (kg per unit width), ``inertia`` (default: a uniform plate), centre of mass ``com``
        (default: the centroid), initial ``velocity`` / ``angular_velocity`` and ``free`` = (x, y, rotation)
        flags (0: that velocity stays as given). Fluid overlapping it is removed. Returns its index."""
        if self.dim != 2:
            raise ValueError("body: polygon bodies are 2D; use builder.solid(inside, lo, hi, ...) in 3D")
        return self._add_body(make_body(vertices, dx=self.dx, layers=self.layers, mass=mass, inertia=inertia,
                                        com=com, velocity=velocity, angular_velocity=angular_velocity, free=free,
                                        material=self._material_index(material), name=f"body{len(self.bodies)}"))

    def solid(self, inside, lo, hi, *, mass: float, inertia, position, orientation=None, velocity=None,
              angular_velocity=None, free=None, material: int = 0) -> int:
        """A rigid body given by ``inside(points) -> bool`` in its own frame (origin: the centre of mass) within
        the box [lo, hi] of that frame: a shell of ``layers`` lattice particles below its surface. ``inertia``
        [d_rot, d_rot] (or a scalar: isotropic) about the centre of mass, body frame; ``position`` the centre
        of mass in the world, ``orientation`` an angle (2D) or unit quaternion (w, x, y, z); ``free`` flags
        (translations, rotations). ``inside`` should be a hashable callable (e.g. a frozen dataclass): it
        is kept for the penetration count. Returns the body's index."""
        if np.size(lo) != self.dim:
            raise ValueError(f"solid: lo and hi need {self.dim} components (the scene is {self.dim}D)")
        return self._add_body(make_solid(inside, lo, hi, dx=self.dx, layers=self.layers, mass=mass, inertia=inertia,
                                         position=position, orientation=orientation, velocity=velocity,
                                         angular_velocity=angular_velocity, free=free,
                                         material=self._material_index(material), name=f"body{len(self.bodies)}"))


def rigid_bodies(parts: list[BodyPart], dtype):
    """The integrator's ``RigidBodies`` for the scene's bodies (rows in the order of ``parts``)."""
    from ..bodies import Bodies
    from ..integrator.rigid import RigidBodies

    offset = np.concatenate([p.offset for p in parts])
    pb = np.concatenate([np.full(len(p.position), i) for i, p in enumerate(parts)])
    initial = Bodies.create(position=[p.com for p in parts], velocity=[p.velocity for p in parts],
                            mass=[p.mass for p in parts], inertia=[p.inertia for p in parts], offset=offset,
                            particle_body=pb, orientation=[p.orientation for p in parts],
                            angular_velocity=[p.angular_velocity for p in parts], free=[p.free for p in parts],
                            dtype=dtype)
    shapes = tuple(tuple(map(tuple, p.shape.tolist())) if isinstance(p.shape, np.ndarray) else p.shape for p in parts)
    return RigidBodies(initial, shapes=shapes)
