"""The driver's pressure probes: sample ``physics.probe.probe_pressure`` at the scene's probe points.

Scene options ``probes`` ('x,y;x,y' or 'x,y,z;...', m) and ``probe_dt`` [s]. With ``probe_dt = 0``
the probes are sampled at every output frame; with ``probe_dt > 0`` the driver runs chunks of
``ceil(probe_dt / dt_ref)`` steps (dt_ref: the scene's reference step) and samples after each, so
the rate is ~1/probe_dt whatever the frame rate (the adaptive step may make an interval somewhat
shorter or longer: the recorded times are the exact sample times). Sampling does not change the
steps: no step is shortened for a probe. Samples are written with the next frame (its commit),
to ``/diagnostics/probe_time`` [T] and ``/diagnostics/probe_pressure`` [T, P]; the points are the
root attr ``probes`` (JSON) and the scene option.
"""

from __future__ import annotations

import math

import jax
import numpy as np

from ..checks import parse_points
from ..physics.probe import probe_pressure


class ProbeSampler:
    """Host side: the jitted interpolation, the sampling rate, and the samples since the last frame."""

    def __init__(self, scene):
        opts = scene.options
        dim = int(np.asarray(scene.particles.position).shape[1])
        self.points = np.asarray(parse_points(opts.get("probes", ""), dim), np.float64).reshape(-1, dim)
        self.probe_dt = float(opts.get("probe_dt", 0.0) or 0.0)
        self.per_chunk = self.active and self.probe_dt > 0
        fluid = np.asarray(scene.particles.kind) == 0
        kernel, pts = scene.scheme.kernel, self.points

        def sample(p):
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
            self.values.append(np.asarray(self._fn(state.particles), np.float64))

    def take(self):
        """(times [T], pressure [T, P]) since the last call, or None when probes are off."""
        if not self.active:
            return None
        out = (np.asarray(self.times, np.float64), np.asarray(self.values, np.float64).reshape(-1, len(self.points)))
        self.times, self.values = [], []
        return out
