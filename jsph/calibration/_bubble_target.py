"""A bubble's centroid history as a calibration target (twin experiments: sigma or a viscosity from a rise).

``CentroidSeriesTarget(times, values, save_every)`` compares the volume-weighted centroid of the light phase
(material >= 1, V_i = m_i / rho_i; ``scenes/_bubble_diagnostics.py``), along ``axis`` (default the vertical),
in the rollout's frames (every ``save_every`` steps) with a series:

    L = sum_k w_k (y_c(t_k) - values_k)^2 / sum_k w_k (values_k - values_0)^2,

y_c interpolated linearly between frames, w_k = 1 for the points inside the frames' time span. The
normalisation by the rise itself (values - values_0) makes L ~ 1 for a bubble that does not move.

    jsph calibrate hysing_tc1 --param surface_tension --target twin/hysing_tc1.h5:bubble_centroid
"""

from __future__ import annotations

import equinox as eqx
import jax.numpy as jnp
import numpy as np

from ._targets import AbstractTarget, points_within


def light_centroid(frames, n_fluid: int, axis: int = -1):
    """[F] volume-weighted centroid of material >= 1 in stacked frames (leaves [F, N, ...])."""
    vol = frames.mass[:, :n_fluid] / frames.density[:, :n_fluid]
    w = jnp.where(frames.material[:, :n_fluid] >= 1, vol, 0.0)
    return jnp.sum(w * frames.position[:, :n_fluid, axis], axis=1) / jnp.sum(w, axis=1)


class CentroidSeriesTarget(AbstractTarget):
    """The light phase's centroid along ``axis`` at ``times`` (module docstring); frames every ``every`` steps."""

    times: np.ndarray
    values: np.ndarray
    n_fluid: int = eqx.field(static=True)
    every: int = eqx.field(static=True, default=10)
    axis: int = eqx.field(static=True, default=-1)

    def __check_init__(self):
        if np.ndim(self.times) != 1 or len(self.times) < 2 or np.shape(self.values) != np.shape(self.times):
            raise ValueError(f"times, values: expected two equal 1D arrays of >= 2 points, got {np.shape(self.times)}"
                             f" and {np.shape(self.values)}")
        if self.every < 1:
            raise ValueError(f"every: must be >= 1, got {self.every}")

    @classmethod
    def from_run(cls, path: str, n_fluid: int, *, every: int = 10, description: str | None = None):
        """The vertical ``/diagnostics/bubble_centroid`` of a jsph HDF5 run (a bubble scene)."""
        import os

        from ..io.hdf5 import read_diagnostics

        d = read_diagnostics(path)
        if "bubble_centroid" not in d:
            raise ValueError(f"--target: {path} has no diagnostics/bubble_centroid (not a bubble scene?)")
        return cls(description or f"bubble centroid of {os.path.basename(path)}", np.asarray(d["time"], float),
                   np.asarray(d["bubble_centroid"], float)[:, -1], n_fluid, every)

    def save_every(self, n_steps: int):
        return self.every

    def within(self, t_end: float) -> CentroidSeriesTarget:
        keep = points_within(self.times, t_end)
        return CentroidSeriesTarget(self.description, np.asarray(self.times)[keep], np.asarray(self.values)[keep],
                                    self.n_fluid, self.every, self.axis)

    def __call__(self, out, p0):
        f = out.frames
        t = f.time
        y = light_centroid(f, self.n_fluid, self.axis)
        times = jnp.asarray(self.times, t.dtype)
        ref = jnp.asarray(self.values, t.dtype)
        sim = jnp.interp(times, t, y)
        w = ((times >= t[0]) & (times <= t[-1] * (1 + 1e-6))).astype(t.dtype)
        rise = ref - ref[0]
        return jnp.sum(w * (sim - ref) ** 2) / jnp.maximum(jnp.sum(w * rise**2), jnp.finfo(t.dtype).tiny)
