"""Calibration targets: what a rollout is compared with.

A target is called as ``target(out, p0) -> scalar loss`` inside jit, where ``out`` is the
``Rollout`` and ``p0`` the initial ``Particles``; ``target.save_every(n_steps)`` says which frames
it needs (None: the final frame and the per-step ``info`` are enough).

* ``AnalyticTarget`` - the scene's analytic solution, provided by the scene itself as
  ``scene.analytic_loss`` (taylor_green: kinetic-energy decay; hydrostatic: final pressure;
  poiseuille: final u(y); see ``jsph/scenes/_analytic.py``).
* ``SeriesTarget(times, values, quantity)`` - a time series (a reference CSV or another run):
  L = mean_k (q(t_k) / s - values_k)^2 / mean_k values_k^2, q interpolated linearly in time from
  the per-step info; quantity "kinetic_energy_ratio" (s = E_0), "kinetic_energy", "max_speed_ratio".
* ``FieldTarget`` (``field_target(rollout, scene, fields)``) - the final frame of another simulation
  of the same particles: L = sum_f |q_f - q_f^target|^2 / |q_f^target|^2 over the fluid rows, and for
  positions mean_i |x_i - x_i^target|^2 / dx^2 (minimum image, so periodic wrapping is no jump).
* ``BodySeriesTarget`` (``_body_target.py``) - a rigid body's velocity / position / force history.
* ``target_from_spec("analytic" | "FILE.csv[:column]" | "FILE.h5[:body_velocity]", scene)`` for the CLI.
"""

from __future__ import annotations

import os

import equinox as eqx
import jax.numpy as jnp
import numpy as np

from ..state import fluid_kinetic_energy


class AbstractTarget(eqx.Module):
    description: str = eqx.field(static=True)

    def save_every(self, n_steps: int):
        return None

    def __call__(self, out, p0):
        raise NotImplementedError


class AnalyticTarget(AbstractTarget):
    """The scene's own analytic solution: ``scene.analytic_loss`` (a jittable ``loss(out, p0)`` that the
    scenes with an analytic solution provide; see ``jsph/scenes/_analytic.py``)."""

    loss: eqx.Module

    @classmethod
    def for_scene(cls, scene) -> AnalyticTarget:
        loss = getattr(scene, "analytic_loss", None)
        if loss is None:
            raise ValueError(f"--target analytic: scene {scene.name!r} has no analytic solution; give a FILE "
                             "target (a CSV series or the HDF5 file of another run)")
        return cls(f"{scene.name}: {loss.description}", loss)

    def save_every(self, n_steps: int):
        return self.loss.save_every(n_steps)

    def __call__(self, out, p0):
        return self.loss(out, p0)


QUANTITIES = ("kinetic_energy_ratio", "kinetic_energy", "max_speed_ratio")


def points_within(times, t_end: float) -> np.ndarray:
    """bool mask of the reference times t <= t_end (a rollout cannot be compared beyond its end)."""
    keep = np.asarray(times) <= t_end * (1 + 1e-9)
    if not keep.any():
        raise ValueError(f"--target: no reference point at t <= {t_end:.4g} (first at {np.min(times):.4g})")
    return keep


class SeriesTarget(AbstractTarget):
    """A time series q(t_k) = values_k; q from the rollout's per-step info (linear in time)."""

    times: np.ndarray
    values: np.ndarray
    quantity: str = eqx.field(static=True)
    n_fluid: int = eqx.field(static=True)

    def __check_init__(self):
        if self.quantity not in QUANTITIES:
            raise ValueError(f"quantity: must be one of {QUANTITIES}, got {self.quantity!r}")

    def __call__(self, out, p0):
        nf = self.n_fluid
        e0 = fluid_kinetic_energy(p0.mass, p0.velocity, nf)
        t = jnp.concatenate([jnp.zeros((1,), out.info.time.dtype), out.info.time])
        if self.quantity == "max_speed_ratio":
            v0 = jnp.sqrt(jnp.max(jnp.sum(p0.velocity[:nf] ** 2, axis=-1)))
            q = jnp.concatenate([v0[None], out.info.max_speed]) / v0
        else:
            q = jnp.concatenate([e0[None], out.info.kinetic_energy])
            if self.quantity == "kinetic_energy_ratio":
                q = q / e0
        times = jnp.asarray(self.times, t.dtype)
        sim = jnp.interp(times, t, q)
        ref = jnp.asarray(self.values, t.dtype)
        # only the reference points the rollout reached (its end time depends on the adaptive step)
        w = (times <= t[-1] * (1 + 1e-6)).astype(t.dtype)
        return jnp.sum(w * (sim - ref) ** 2) / jnp.maximum(jnp.sum(w * ref**2), jnp.finfo(t.dtype).tiny)

    def within(self, t_end: float) -> SeriesTarget:
        """Only the points with t <= t_end (the rollout cannot be compared beyond its end)."""
        keep = points_within(self.times, t_end)
        return SeriesTarget(self.description, np.asarray(self.times)[keep], np.asarray(self.values)[keep],
                            self.quantity, self.n_fluid)


class FieldTarget(AbstractTarget):
    """Final-frame fields of another simulation of the same particles (fluid rows); positions are
    compared by their minimum-image displacement and normalised by the particle spacing."""

    reference: dict
    n_fluid: int = eqx.field(static=True)
    box: eqx.Module
    spacing: float = eqx.field(static=True)

    def __call__(self, out, p0):
        nf, fr = self.n_fluid, out.final
        total = 0.0
        for name, ref in self.reference.items():
            q = getattr(fr, name)[:nf]
            ref = jnp.asarray(ref, q.dtype)[:nf]
            if name == "position":
                d = self.box.displacement(q, ref) / self.spacing
                total = total + jnp.mean(jnp.sum(d * d, axis=-1))
            else:
                total = total + jnp.sum((q - ref) ** 2) / jnp.maximum(jnp.sum(ref**2), 1e-300)
        return total


def field_target(result_or_frame, scene, fields=("velocity",)) -> FieldTarget:
    """A FieldTarget from a ``Rollout`` (its final frame) or a ``Frame``."""
    frame = getattr(result_or_frame, "final", result_or_frame)
    for f in fields:
        if getattr(frame, f).shape != getattr(scene.particles, f).shape:
            raise ValueError(f"target: field {f} has shape {getattr(frame, f).shape}, the scene's is "
                             f"{getattr(scene.particles, f).shape}")
    spacing = float(np.mean(np.asarray(scene.particles.spacing)))
    return FieldTarget(f"final {', '.join(fields)} of another simulation",
                       {f: np.asarray(getattr(frame, f)) for f in fields}, scene.scheme.n_fluid, scene.scheme.box,
                       spacing)


def _quantity_of(column: str) -> str:
    c = column.lower()
    if "ekin" in c or "kinetic" in c:
        return "kinetic_energy_ratio" if ("0" in c or "ratio" in c) else "kinetic_energy"
    if "umax" in c or "max_speed" in c:
        return "max_speed_ratio"
    raise ValueError(f"--target: cannot tell what column {column!r} measures; use a column named like "
                     f"Ekin_over_Ekin0, kinetic_energy or umax_over_U")


def target_from_spec(spec, scene):
    """'analytic', a CSV (path or a path inside ../shared/reference, optionally ':column'), an
    HDF5 run (its kinetic_energy diagnostics), a target object, or a callable (out, p0) -> loss."""
    if callable(spec) and not isinstance(spec, str):
        return spec
    if spec == "analytic":
        return AnalyticTarget.for_scene(scene)
    path, column = spec, None
    if not os.path.exists(path) and ":" in spec:
        path, column = spec.rsplit(":", 1)
    nf = scene.scheme.n_fluid
    if path.endswith((".h5", ".hdf5")):
        from ..io.compat import check_jsph_file
        from ..io.hdf5 import read_diagnostics

        if not os.path.exists(path):
            raise FileNotFoundError(f"--target: {path} not found")
        if column == "bubble_centroid":
            from ._bubble_target import CentroidSeriesTarget

            check_jsph_file(path, {"scene": scene.name}, purpose="--target")
            return CentroidSeriesTarget.from_run(path, nf)
        if column is not None:
            from ._body_target import BODY_QUANTITIES, BodySeriesTarget

            if column not in BODY_QUANTITIES:
                raise ValueError(f"--target: {spec}: an HDF5 target takes :QUANTITY with QUANTITY one of "
                                 f"{', '.join(BODY_QUANTITIES)} (the first body's history) or bubble_centroid, "
                                 f"got {column!r}")
        check_jsph_file(path, {"scene": scene.name}, purpose="--target")  # a jsph file of this scene, or why not
        if column is not None:
            return BodySeriesTarget.from_run(path, column)
        d = read_diagnostics(path)
        if "kinetic_energy" not in d:
            raise ValueError(f"--target: {path} has no diagnostics/kinetic_energy")
        return SeriesTarget(f"kinetic energy of {os.path.basename(path)}", np.asarray(d["time"]),
                            np.asarray(d["kinetic_energy"]), "kinetic_energy", nf)
    if path.endswith(".csv"):
        from ..reference import reference_dir

        full = path
        if not os.path.exists(full):
            try:
                full = os.path.join(reference_dir(), path)
            except FileNotFoundError:
                pass
        if not os.path.exists(full):
            raise FileNotFoundError(f"--target: {path} not found (neither as a path nor in the reference folder)")
        cols = _read_csv(full)
        tcol = next((k for k in cols if k.lower() in ("t", "time")), None)
        if tcol is None:
            raise ValueError(f"--target: {path} has no 't' or 'time' column (columns: {', '.join(cols)})")
        if column is None:
            known = [k for k in cols if k != tcol and _known(k)]
            kinetic = [k for k in known if _quantity_of(k).startswith("kinetic")]
            column = (kinetic or known or [None])[0]
            if column is None:
                raise ValueError(f"--target: say which column of {path} to fit ({', '.join(cols)}): FILE:column")
        if column not in cols:
            raise ValueError(f"--target: column {column!r} not in {path} ({', '.join(cols)})")
        return SeriesTarget(f"{column} of {os.path.basename(path)}", np.asarray(cols[tcol], float),
                            np.asarray(cols[column], float), _quantity_of(column), nf)
    raise ValueError(f"--target: expected 'analytic', a .csv or an .h5 file, got {spec!r}")


def _known(column):
    try:
        _quantity_of(column)
        return True
    except ValueError:
        return False


def _read_csv(path):
    import csv

    with open(path, newline="") as f:
        lines = [ln for ln in f.read().splitlines() if ln.strip() and not ln.startswith("#")]
    rows = list(csv.reader(lines))
    return {name.strip(): np.array([float(r[k]) for r in rows[1:]]) for k, name in enumerate(rows[0])}
