"""HDF5 output (layout documented in docs/output.md).

    /time                    [F]            simulated time of each frame
    /particles/<field>       [F, N, ...]    position, velocity, density, pressure, mass, h, material, kind
                                            (kind: 0 fluid, 1 wall, 2 body)
    /diagnostics/<name>      [F]            scene time series (e.g. surge front, kinetic energy, total mass)
    /validation              attrs          the scene's validation figures (JSON in attr 'json')
    root attrs: 'config' (scene configuration as JSON), 'jsph_version', 'scene', 'dt'
Frames are appended (resizable datasets) and the file is flushed after every frame, so an
interrupted run leaves a readable file with every frame written so far.
"""

from __future__ import annotations

import json

import h5py
import numpy as np

FIELDS = ("position", "velocity", "density", "pressure", "mass", "h", "material", "kind")


def _jsonable(v):
    if isinstance(v, (np.floating, np.integer)):
        return v.item()
    if isinstance(v, np.ndarray):
        return v.tolist()
    if isinstance(v, (list, tuple)):
        return [_jsonable(x) for x in v]
    if isinstance(v, dict):
        return {k: _jsonable(x) for k, x in v.items()}
    return v


class FrameWriter:
    """Appends frames of a run to ``path`` (host side; never called inside jit)."""

    def __init__(self, path: str, scene, *, resume: bool = False):
        from .. import __version__

        self.path = path
        if resume:
            self.f = h5py.File(path, "a")
            self.n = int(self.f["time"].shape[0])  # committed frames; a torn frame after them is overwritten
            return
        self.f = h5py.File(path, "w")
        self.f.attrs["config"] = json.dumps(_jsonable(scene.options), sort_keys=True)
        self.f.attrs["jsph_version"] = __version__
        self.f.attrs["scene"] = scene.name
        self.f.attrs["dt"] = scene.dt
        self.f.attrs["n_fluid"] = scene.scheme.n_fluid
        self.f.create_dataset("time", shape=(0,), maxshape=(None,), dtype="f8")
        self.f.create_group("particles")
        self.f.create_group("diagnostics")
        self.n = 0

    def write(self, particles, time: float, diagnostics=None):
        """Append one frame. Diagnostics are computed before the file is touched, and /time is
        written last: it is the commit marker, readers use len(/time) frames."""
        frame = {k: np.asarray(getattr(particles, k)) for k in FIELDS}
        fluid = frame["kind"] == 0
        diag = {"kinetic_energy": float(0.5 * np.sum(frame["mass"][fluid] * np.sum(frame["velocity"][fluid] ** 2, axis=1))),
                "total_mass": float(np.sum(frame["mass"].astype(np.float64)))}
        if diagnostics is not None:
            diag.update(diagnostics({**frame, "time": time}))
        g = self.f["particles"]
        for k, a in frame.items():
            if k not in g:
                g.create_dataset(k, shape=(0,) + a.shape, maxshape=(None,) + a.shape, dtype=a.dtype,
                                 chunks=(1,) + a.shape, compression="gzip", compression_opts=1)
            ds = g[k]
            ds.resize(self.n + 1, axis=0)
            ds[self.n] = a
        dg = self.f["diagnostics"]
        for k, v in diag.items():
            if k not in dg:
                dg.create_dataset(k, shape=(self.n,), maxshape=(None,), dtype="f8", fillvalue=np.nan)
            dg[k].resize(self.n + 1, axis=0)
            dg[k][self.n] = v
        self.f.flush()
        self.f["time"].resize(self.n + 1, axis=0)
        self.f["time"][self.n] = time
        self.n += 1
        self.f.flush()

    def close(self):
        if self.f:
            self.f.close()
            self.f = None

    @staticmethod
    def write_validation(path: str, validation: dict):
        with h5py.File(path, "a") as f:
            g = f.require_group("validation")
            g.attrs["json"] = json.dumps(_jsonable(validation))


def read_frame(path: str, index: int = -1) -> dict:
    """One frame as a dict of NumPy arrays (plus 'time')."""
    with h5py.File(path, "r") as f:
        n = f["time"].shape[0]
        i = index + n if index < 0 else index
        if not 0 <= i < n:
            raise IndexError(f"frame {index} out of range: {path!r} has {n} frames")
        out = {k: f["particles"][k][i] for k in f["particles"]}
        out["time"] = float(f["time"][i])
    return out


def last_good_state(path: str, particles):
    """(Particles, time) from the last frame of ``path``, cast like ``particles`` (for --resume).

    The file must come from the same scene configuration (same particle count and order)."""
    import equinox as eqx
    import jax.numpy as jnp

    with h5py.File(path, "r") as f:
        if "time" not in f or f["time"].shape[0] == 0:
            raise ValueError(f"resume: {path!r} holds no frame to resume from")
        n_file = f["particles/position"].shape[1]
        if n_file != particles.n:
            raise ValueError(f"resume: {path!r} has {n_file} particles, the scene has {particles.n}; "
                             "use the same scene options as the original run")
        last = f["time"].shape[0] - 1  # the last committed frame (see FrameWriter.write)
        fields = {k: f["particles"][k][last] for k in ("position", "velocity", "density", "pressure", "h")}
        time = float(f["time"][last])
    names = tuple(fields)
    values = tuple(jnp.asarray(fields[k], getattr(particles, k).dtype) for k in names)
    return eqx.tree_at(lambda p: tuple(getattr(p, k) for k in names), particles, values), time


def read_diagnostics(path: str) -> dict:
    with h5py.File(path, "r") as f:
        n = f["time"].shape[0]
        out = {k: f["diagnostics"][k][:n] for k in f["diagnostics"]}
        out["time"] = f["time"][:]
    return out


def read_config(path: str) -> dict:
    with h5py.File(path, "r") as f:
        return json.loads(f.attrs["config"])
