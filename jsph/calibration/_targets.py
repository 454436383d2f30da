"""Calibration targets: what a rollout is compared with.

A target is called as ``target(out, p0) -> scalar loss`` inside jit, where ``out`` is the
``Rollout`` and ``p0`` the initial ``Particles``; ``target.save_every(n_steps)`` says which frames
it needs (None: the final frame and the per-step ``info`` are enough).

* ``AnalyticTarget`` - the scene's analytic solution:
    taylor_green: L = mean_n (E_n / (E_0 exp(-16 pi^2 t_n / Re)) - 1)^2, E_n the fluid kinetic energy
                  after step n (Taylor & Green 1937; the decay of ``05_analytic/taylor_green_2d_Re100_decay.csv``);
    hydrostatic:  L = mean_interior ((p - rho0 g (H - y)) / (rho0 g H))^2 at the final frame, over the
                  fluid particles that start more than 3 dx from the bottom and the free surface;
    poiseuille:   L = mean ((u - u_series(y, t)) / u_max)^2 at the final frame (Morris et al. 1997).
* ``SeriesTarget(times, values, quantity)`` - a time series (a reference CSV or another run):
  L = mean_k (q(t_k) / s - values_k)^2 / mean_k values_k^2, q interpolated linearly in time from
  the per-step info; quantity "kinetic_energy_ratio" (s = E_0), "kinetic_energy", "max_speed_ratio".
* ``FieldTarget`` (``field_target(rollout, scene, fields)``) - the final frame of another simulation
  of the same particles: L = sum_f |q_f - q_f^target|^2 / |q_f^target|^2 over the fluid rows, and for
  positions mean_i |x_i - x_i^target|^2 / dx^2 (minimum image, so periodic wrapping is no jump).
* ``target_from_spec("analytic" | "FILE.csv[:column]" | "FILE.h5", scene)`` for the CLI.
"""

from __future__ import annotations

import math
import os

import equinox as eqx
import jax.numpy as jnp
import numpy as np


def fluid_kinetic_energy(mass, velocity, n_fluid: int):
    return 0.5 * jnp.sum(mass[:n_fluid] * jnp.sum(velocity[:n_fluid] ** 2, axis=-1))


class AbstractTarget(eqx.Module):
    description: str = eqx.field(static=True)

    def save_every(self, n_steps: int):
        return None

    def __call__(self, out, p0):
        raise NotImplementedError


class AnalyticTarget(AbstractTarget):
    """The scene's analytic solution (see the module docstring for each scene's loss)."""

    scene_name: str = eqx.field(static=True)
    n_fluid: int = eqx.field(static=True)
    constants: tuple = eqx.field(static=True)
    interior: np.ndarray | None = None

    @classmethod
    def for_scene(cls, scene) -> AnalyticTarget:
        name, opts, nf = scene.name, scene.options, scene.scheme.n_fluid
        if name == "taylor_green":
            return cls("taylor_green: kinetic-energy decay vs exp(-16 pi^2 t/Re)", name, nf, (float(opts["re"]),))
        if name == "hydrostatic":
            from ..scenes.hydrostatic import RHO0, G

            y0 = np.asarray(scene.particles.position[:nf, 1])
            H, dx = float(opts["depth"]), float(opts["dx"])
            interior = jnp.asarray(((y0 > 3 * dx) & (y0 < H - 3 * dx)).astype(np.float64),
                                   scene.particles.position.dtype)
            return cls("hydrostatic: final pressure vs rho0 g (H - y)", name, nf, (H, G, RHO0), interior)
        if name == "poiseuille":
            from ..scenes.poiseuille import NU, U_MAX, F, L

            return cls("poiseuille: final u(y) vs the start-up series", name, nf, (F, L, NU, U_MAX))
        raise ValueError(f"--target analytic: no analytic solution for scene {name!r} "
                         f"(available: taylor_green, hydrostatic, poiseuille); give a FILE target")

    def __call__(self, out, p0):
        nf = self.n_fluid
        if self.scene_name == "taylor_green":
            (re,) = self.constants
            e0 = fluid_kinetic_energy(p0.mass, p0.velocity, nf)
            exact = e0 * jnp.exp(-16.0 * math.pi**2 * out.info.time / re)
            return jnp.mean((out.info.kinetic_energy / exact - 1.0) ** 2)
        fr = out.final
        if self.scene_name == "hydrostatic":
            H, g, rho0 = self.constants
            y, p = fr.position[:nf, 1], fr.pressure[:nf]
            err = (p - rho0 * g * (H - y)) / (rho0 * g * H)
            return jnp.sum(self.interior * err**2) / jnp.sum(self.interior)
        F, L, nu, umax = self.constants
        y, u = fr.position[:nf, 1], fr.velocity[:nf, 0]
        return jnp.mean(((u - poiseuille_series(y, fr.time, F, L, nu)) / umax) ** 2)


def poiseuille_series(y, t, F, L, nu, n_terms: int = 100):
    """Start-up Poiseuille u(y, t) (jnp version of ``scenes.poiseuille.series``)."""
    k = 2.0 * jnp.arange(n_terms) + 1.0
    terms = (4 * F * L**2 / (nu * math.pi**3 * k**3) * jnp.sin(k * math.pi * y[:, None] / L)
             * jnp.exp(-(k**2) * math.pi**2 * nu * t / L**2))
    return F / (2 * nu) * y * (L - y) - jnp.sum(terms, axis=1)


QUANTITIES = ("kinetic_energy_ratio", "kinetic_energy", "max_speed_ratio")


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
        sim = jnp.interp(jnp.asarray(self.times, t.dtype), t, q)
        ref = jnp.asarray(self.values, t.dtype)
        return jnp.mean((sim - ref) ** 2) / jnp.mean(ref**2)

    def within(self, t_end: float) -> SeriesTarget:
        """Only the points with t <= t_end (the rollout cannot be compared beyond its end)."""
        keep = np.asarray(self.times) <= t_end * (1 + 1e-9)
        if not keep.any():
            raise ValueError(f"--target: no reference point at t <= {t_end:.4g} (first at {np.min(self.times):.4g})")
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
        from ..io.hdf5 import read_diagnostics

        if not os.path.exists(path):
            raise FileNotFoundError(f"--target: {path} not found")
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
