"""A rigid body's history as a calibration target (twin experiments, measured entry velocities).

``BodySeriesTarget(times, values, quantity, body, component)`` compares the rollout's per-step body
history (``Rollout.info.body_velocity`` / ``body_position`` / ``body_force``, [S, B, d]) with a series:

    L = sum_k w_k |q(t_k) - values_k|^2 / sum_k w_k |values_k|^2,

q interpolated linearly in time between the rollout's steps, w_k = 1 for the reference points inside the
interval the rollout covered ([t_1, t_S]; the adaptive step decides where it ends) and 0 outside.
``component`` picks one axis (e.g. 1 = the vertical velocity of a 2D wedge; values then [K]); None
compares the whole vector (values [K, d]).

    jsph calibrate wedge_drop --param body_mass --target twin/wedge_drop.h5:body_velocity --set mass=120
fits the mass from the body velocity recorded in the frames of another run of the scene (a twin
experiment); from Python ``BodySeriesTarget.from_run(h5_path, "body_velocity", component=1)``.
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from ._targets import AbstractTarget, points_within

BODY_QUANTITIES = ("body_velocity", "body_position", "body_force")


class BodySeriesTarget(AbstractTarget):
    """Body ``body``'s ``quantity`` at ``times`` (see the module docstring for the loss)."""

    times: np.ndarray
    values: np.ndarray
    quantity: str = eqx.field(static=True)
    body: int = eqx.field(static=True, default=0)
    component: int | None = eqx.field(static=True, default=None)

    def __check_init__(self):
        if self.quantity not in BODY_QUANTITIES:
            raise ValueError(f"quantity: must be one of {BODY_QUANTITIES}, got {self.quantity!r}")
        if np.ndim(self.times) != 1 or len(self.times) == 0:
            raise ValueError(f"times: expected a non-empty 1D array, got shape {np.shape(self.times)}")
        want = 1 if self.component is not None else 2
        if np.ndim(self.values) != want or np.shape(self.values)[0] != len(self.times):
            raise ValueError(f"values: expected shape ({len(self.times)},{'' if want == 1 else ' d'}) for "
                             f"component={self.component}, got {np.shape(self.values)}")

    @classmethod
    def from_run(cls, path: str, quantity: str = "body_velocity", *, body: int = 0, component: int | None = None,
                 description: str | None = None) -> BodySeriesTarget:
        """The body history in the frames of a jsph HDF5 run (``/diagnostics/<quantity>`` [F, B, d])."""
        import os

        from ..io.hdf5 import read_diagnostics

        if quantity not in BODY_QUANTITIES:
            raise ValueError(f"quantity: must be one of {BODY_QUANTITIES}, got {quantity!r}")
        d = read_diagnostics(path)
        if quantity not in d:
            raise ValueError(f"--target: {path} has no diagnostics/{quantity} (a run without rigid bodies?)")
        q = np.asarray(d[quantity], np.float64)
        if not 0 <= body < q.shape[1]:
            raise ValueError(f"body: must be in 0..{q.shape[1] - 1} ({path} has {q.shape[1]} bodies), got {body}")
        q = q[:, body] if component is None else q[:, body, component]
        t = np.asarray(d["time"], np.float64)
        keep = t > 0  # frame 0 is the initial state, which the rollout's per-step history does not hold
        return cls(description or f"{quantity} of {os.path.basename(path)}", t[keep], q[keep], quantity, body,
                   component)

    def within(self, t_end: float) -> BodySeriesTarget:
        keep = points_within(self.times, t_end)
        return BodySeriesTarget(self.description, np.asarray(self.times)[keep], np.asarray(self.values)[keep],
                                self.quantity, self.body, self.component)

    def __call__(self, out, p0):
        t = out.info.time
        q = getattr(out.info, self.quantity)[:, self.body]  # [S, d]
        if self.component is not None:
            q = q[:, self.component : self.component + 1]
        times = jnp.asarray(self.times, t.dtype)
        ref = jnp.asarray(self.values, t.dtype).reshape(len(self.times), -1)
        sim = jax.vmap(lambda col: jnp.interp(times, t, col), in_axes=1, out_axes=1)(q)
        tol = 1e-6 * t[-1]
        w = ((times >= t[0] - tol) & (times <= t[-1] + tol)).astype(t.dtype)[:, None]
        return jnp.sum(w * (sim - ref) ** 2) / jnp.maximum(jnp.sum(w * ref**2), jnp.finfo(t.dtype).tiny)
