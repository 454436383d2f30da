"""The driver's pressure probes: sample ``physics.probe.probe_pressure`` at the scene's probe points.

Scene options ``probes`` ('x,y;x,y' or 'x,y,z;...', m) and ``probe_dt`` [s]. With ``probe_dt = 0``
the probes are sampled at every output frame; with ``probe_dt > 0`` the driver runs chunks of
``ceil(probe_dt / dt_ref)`` steps (dt_ref: the scene's reference step) and samples after each, so
the rate is ~1/probe_dt whatever the frame rate (the adaptive step may make an interval somewhat
shorter or longer: the recorded times are the exact sample times). Sampling does not change the
steps: no step is shortened for a probe. Samples are written with the next frame (its commit),
to ``/diagnostics/probe_time`` [T] and ``/diagnostics/probe_pressure`` [T, P]; the points are the
root attr ``probes`` (JSON) and the scene option.

Body probes (option ``body_probes``: points where they are at t = 0, e.g. on a wedge's face) move rigidly
with the scene's first rigid body, x_k(t) = X(t) + R(t) R(0)^T (x_k(0) - X(0)); their pressures are the
columns after the fixed probes (root attr ``body_probes``). A point on the body surface sees fluid on
one side only: the Shepard normalisation is what makes that estimate the fluid's pressure there.
"""

from __future__ import annotations

import math

import jax
import jax.numpy as jnp
import numpy as np

from ..bodies import rotation_matrix
from ..checks import parse_points
from ..integrator.rigid import rigid_of
from ..physics.probe import probe_pressure


def _body_offsets(scene, points: np.ndarray) -> np.ndarray:
    """Body-frame offsets of ``points`` (their t = 0 positions) from the first rigid body's centre of mass."""
    if not len(points):
        return points
    rigid = rigid_of(scene.motions)
    if rigid is None or rigid.initial.n == 0:
        raise ValueError(f"body_probes: scene {scene.name!r} has no rigid body; use probes for fixed points")
    b = rigid.start(scene.params)
    rot0 = np.asarray(rotation_matrix(b.orientation[:1])[0], np.float64)
    return (points - np.asarray(b.position[0], np.float64)) @ rot0


class ProbeSampler:
    """Host side: the jitted interpolation, the sampling rate, and the samples since the last frame."""

    def __init__(self, scene):
        opts = scene.options
        dim = int(np.asarray(scene.particles.position).shape[1])
        fixed = np.asarray(parse_points(opts.get("probes", ""), dim), np.float64).reshape(-1, dim)
        moving = np.asarray(parse_points(opts.get("body_probes", ""), dim), np.float64).reshape(-1, dim)
        self.points = np.concatenate([fixed, moving])
        self.probe_dt = float(opts.get("probe_dt", 0.0) or 0.0)
        self.per_chunk = self.active and self.probe_dt > 0
        fluid = np.asarray(scene.particles.kind) == 0
        kernel = scene.scheme.kernel
        offsets = _body_offsets(scene, moving)

        def sample(p, bodies):
            pts = jnp.asarray(fixed, p.position.dtype)
            if len(moving):
                rot = rotation_matrix(bodies.orientation[:1])[0]
                pts = jnp.concatenate([pts, bodies.position[0] + jnp.asarray(offsets, p.position.dtype) @ rot.T])
            return probe_pressure(pts, p.position, p.pressure, p.mass, p.density, p.h, fluid, kernel)

        self._fn = jax.jit(sample)
        self.times: list[float] = []
        self.values: list[np.ndarray] = []

    @property
    def active(self) -> bool:
        return len(self.points) > 0

    def chunk_steps(self, frame_chunk: int, dt_ref: float) -> int:
        """Steps per chunk: the frame chunk, or fewer to sample at the probe rate."""
        if not self.per_chunk:
            return frame_chunk
        return max(1, min(frame_chunk, int(math.ceil(self.probe_dt / dt_ref - 1e-9))))

    def sample(self, state):
        if self.active:
            self.times.append(float(state.time))
            self.values.append(np.asarray(self._fn(state.particles, state.bodies), np.float64))

    def take(self):
        """(times [T], pressure [T, P]) since the last call, or None when probes are off."""
        if not self.active:
            return None
        out = (np.asarray(self.times, np.float64), np.asarray(self.values, np.float64).reshape(-1, len(self.points)))
        self.times, self.values = [], []
        return out
