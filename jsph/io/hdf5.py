"""HDF5 output (layout documented in docs/output.md).

    /time                    [F]            simulated time of each frame
    /particles/<field>       [F, N, ...]    position, velocity, density, pressure, mass, h, material, kind
                                            (kind: 0 fluid, 1 wall, 2 body)
    /state/<name>            [F, ...]       optional extra state passed by the driver (e.g. dt, acceleration)
    /diagnostics/<name>      [F]            scene time series (e.g. surge front, kinetic energy, total mass)
    /diagnostics/body_*      [F, B, ...]    rigid bodies: position, velocity, orientation, angular_velocity,
                                            force, torque (hydrodynamic loads); n_penetrated [F]
    /diagnostics/probe_time  [T]            pressure probes (scene options probes, probe_dt): sample times,
    /diagnostics/probe_pressure [T, P]      and the pressure at each probe point (root attr 'probes')
    /validation              attrs          the scene's validation figures (JSON in attr 'json')
    root attrs: 'config' (scene options as JSON), 'params' (actual parameter leaves as JSON),
                'case' (the resolved case file, TOML), 'jsph_version', 'scene', 'dt', 'n_fluid'
Frames are appended (resizable datasets). The file is opened for each frame and closed after it
(/time written last), so another process (a Jupyter notebook watching a run) can open it for
reading between frames. Each change is committed to the file and to ``SCENE.h5.backup`` behind a
marker (``io/journal.py``): a run killed at any moment leaves a whole file with every frame
committed so far (``--resume`` restores it from the backup if the kill tore the last write). ``DIR/SCENE.xdmf`` (ParaView) and ``DIR/SCENE.case.toml`` are written beside it.
"""

from __future__ import annotations

import json
import time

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


#: a reader holding the file open blocks the writer this long before it writes without the lock
WRITER_LOCK_WAIT_S = 2.0
#: a reader waits this long for a frame being written
READER_LOCK_WAIT_S = 30.0


def open_h5(path: str, mode: str = "r", *, wait: float | None = None) -> h5py.File:
    """``h5py.File(path, mode)`` that waits while another process holds the file lock.

    Readers wait (the writer holds the file only while it writes one frame); the writer waits
    ``WRITER_LOCK_WAIT_S`` and then opens without locking: a reader that keeps the file open
    must not stop a run (it sees the new frames when it reopens the file)."""
    wait = (READER_LOCK_WAIT_S if mode == "r" else WRITER_LOCK_WAIT_S) if wait is None else wait
    t0, delay = time.monotonic(), 0.005
    while True:
        try:
            return h5py.File(path, mode)
        except OSError as e:  # BlockingIOError: "unable to lock file"
            if "lock" not in str(e).lower():
                raise
            if time.monotonic() - t0 > wait:
                if mode == "r":
                    raise
                return h5py.File(path, mode, locking=False)
        time.sleep(delay)
        delay = min(0.1, 2 * delay)


class FrameWriter:
    """Appends frames of a run to ``path`` (host side; never called inside jit).

    ``FrameWriter(path, scene, resume=False, run=None, xdmf=True, case_file=True, case_text=None)``:
    ``run`` holds the run settings of the case file's [output] table (frames, t_end, dir); ``xdmf``
    keeps ``SCENE.xdmf`` up to date; ``case_file`` writes the resolved ``SCENE.case.toml`` beside the
    file; ``case_text`` replaces the case derived from the scene. Every change goes through
    ``io/journal.py`` (a backup copy and a commit marker), so a kill at any moment leaves a whole
    file; ``close()`` after a clean end removes the backup.
    """

    def __init__(self, path: str, scene, *, resume: bool = False, run: dict | None = None, xdmf: bool = True,
                 case_file: bool = True, case_text: str | None = None):
        from .case import case_from_scene, case_path_for
        from .journal import Journal

        self.path, self.xdmf = path, xdmf
        if resume:
            self.journal = Journal(path, fresh=False)
            with open_h5(path, "a") as f:
                self.n = int(f["time"].shape[0])  # committed frames; a torn frame after them is overwritten
                self.times = [float(t) for t in f["time"][: self.n]]
                self._fields = _field_specs(f)
            return
        from .case import to_toml

        case_text = case_text if case_text is not None else to_toml(case_from_scene(scene, output=run))
        attrs = _root_attrs(scene, case_text)
        self.journal = Journal(path, fresh=True)
        self.journal.commit(lambda p: _create(p, attrs))
        if case_file:
            with open(case_path_for(path), "w") as cf:
                cf.write(case_text)
        self.n, self.times, self._fields = 0, [], {}

    def write(self, particles, time: float, diagnostics=None, *, probes=None, **extra):
        """Append one frame. Diagnostics are computed before the file is touched, and /time is
        written last: it is the commit marker, readers use len(/time) frames. ``extra``: more
        state of this frame (arrays or scalars, e.g. ``dt=..., acceleration=...``) -> /state/<name>.
        ``probes``: (times [T], pressure [T, P]) sampled since the previous frame -> appended to
        /diagnostics/probe_time and /diagnostics/probe_pressure."""
        frame = {k: np.asarray(getattr(particles, k)) for k in FIELDS}
        fluid = frame["kind"] == 0
        diag = {"kinetic_energy": float(0.5 * np.sum(frame["mass"][fluid] * np.sum(frame["velocity"][fluid] ** 2, axis=1))),
                "total_mass": float(np.sum(frame["mass"].astype(np.float64)))}
        if diagnostics is not None:
            diag.update(diagnostics({**frame, "time": time}))
        state = {k: np.asarray(v) for k, v in extra.items() if v is not None}
        self.journal.commit(lambda p: _append_frame(p, self.n, frame, state, diag, time, probes))
        for group, arrays in (("particles", frame), ("state", state)):
            for k, a in arrays.items():
                self._fields[f"{group}/{k}"] = (a.shape, a.dtype)
        self.n += 1
        self.times = self.times[: self.n - 1] + [float(time)]
        if self.xdmf:
            from .xdmf import write_xdmf_index

            write_xdmf_index(self.path, self.times, self._fields)

    def write_validation(self, validation: dict):
        """The scene's validation figures -> /validation attr 'json'."""
        text = json.dumps(_jsonable(validation))

        def change(p):
            with open_h5(p, "a") as f:
                f.require_group("validation").attrs["json"] = text

        self.journal.commit(change)

    def close(self):
        """After a clean end: the backup copy is removed (nothing stays open between frames)."""
        self.journal.finish()


def _root_attrs(scene, case_text: str) -> dict:
    from .._version import __version__
    from .case import params_dict

    return {"config": json.dumps(_jsonable(scene.options), sort_keys=True),
            "params": json.dumps(params_dict(scene.params), sort_keys=True), "case": case_text,
            "jsph_version": __version__, "scene": scene.name, "dt": scene.dt, "n_fluid": scene.scheme.n_fluid,
            "scheme": json.dumps(scene.scheme.describe()),  # the stages and terms, in order
            "layout": json.dumps(scene.scheme.layout.describe()),  # row blocks
            "time_step": repr(scene.stepper), "probes": json.dumps(_probe_points(scene)),
            "body_probes": json.dumps(_probe_points(scene, "body_probes"))}


def _probe_points(scene, option: str = "probes") -> list:
    from ..checks import parse_points

    text = (getattr(scene, "options", None) or {}).get(option, "")
    return [list(p) for p in parse_points(text)] if text else []


def _create(path: str, attrs: dict):
    with open_h5(path, "w") as f:
        for k, v in attrs.items():
            f.attrs[k] = v
        f.create_dataset("time", shape=(0,), maxshape=(None,), dtype="f8")
        f.create_group("particles")
        f.create_group("diagnostics")


def _append_frame(path: str, n: int, frame: dict, state: dict, diag: dict, time: float, probes=None):
    """Frame ``n`` into ``path``; /time last (readers between frames see whole frames only)."""
    with open_h5(path, "a") as f:
        if probes is not None:
            _append_rows(f["diagnostics"], "probe_time", probes[0])
            _append_rows(f["diagnostics"], "probe_pressure", probes[1])
        for group, arrays in (("particles", frame), ("state", state)):
            for k, a in arrays.items():
                _append(f.require_group(group), k, a, n)
        dg = f["diagnostics"]
        for k, v in diag.items():
            v = np.asarray(v, np.float64)  # a scalar, or an array per frame (e.g. body_position [B, d])
            if k not in dg:
                dg.create_dataset(k, shape=(n,) + v.shape, maxshape=(None,) + v.shape, dtype="f8", fillvalue=np.nan)
            dg[k].resize(n + 1, axis=0)
            dg[k][n] = v
        f.flush()
        f["time"].resize(n + 1, axis=0)
        f["time"][n] = time


def _append_rows(group, name: str, rows: np.ndarray):
    """Append ``rows`` [T, ...] to the resizable dataset ``name`` (created on first use)."""
    rows = np.asarray(rows, np.float64)
    if name not in group:
        group.create_dataset(name, shape=(0,) + rows.shape[1:], maxshape=(None,) + rows.shape[1:], dtype="f8",
                             chunks=True)
    ds = group[name]
    n0 = ds.shape[0]
    ds.resize(n0 + rows.shape[0], axis=0)
    ds[n0:] = rows


def _append(group, name: str, a: np.ndarray, n: int):
    if name not in group:
        chunks = (1,) + a.shape if a.ndim else None
        group.create_dataset(name, shape=(0,) + a.shape, maxshape=(None,) + a.shape, dtype=a.dtype,
                             chunks=chunks or True, **({"compression": "gzip", "compression_opts": 1} if a.ndim else {}))
    ds = group[name]
    ds.resize(n + 1, axis=0)
    ds[n] = a


def _field_specs(f) -> dict:
    out = {}
    for g in ("particles", "state"):
        if g in f:
            for k, ds in f[g].items():
                out[f"{g}/{k}"] = (ds.shape[1:], ds.dtype)
    return out


def read_frame(path: str, index: int = -1) -> dict:
    """One frame as a dict of NumPy arrays (plus 'time')."""
    with open_h5(path) as f:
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

    with open_h5(path) as f:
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
    """The per-frame diagnostics (one value per frame, plus 'time'); probes: ``read_probes``."""
    with open_h5(path) as f:
        n = f["time"].shape[0]
        out = {k: f["diagnostics"][k][:n] for k in f["diagnostics"] if not k.startswith("probe_")}
        out["time"] = f["time"][:]
    return out


def read_probes(path: str) -> dict:
    """Pressure probes of a run: 'time' [T], 'pressure' [T, P], 'points' [P, d] (empty without probes): the
    fixed points, then the body probes at their t = 0 positions ('n_body_probes' of them, the last columns)."""
    with open_h5(path) as f:
        d = f["diagnostics"]
        points = json.loads(f.attrs["probes"]) if "probes" in f.attrs else []
        moving = json.loads(f.attrs["body_probes"]) if "body_probes" in f.attrs else []
        points = points + moving
        if "probe_time" not in d:
            return {"time": np.zeros(0), "pressure": np.zeros((0, len(points))), "points": np.asarray(points),
                    "n_body_probes": len(moving)}
        return {"time": d["probe_time"][:], "pressure": d["probe_pressure"][:], "points": np.asarray(points, float),
                "n_body_probes": len(moving)}


def read_config(path: str) -> dict:
    """The scene options of the run (JSON attr 'config')."""
    with open_h5(path) as f:
        return json.loads(f.attrs["config"])


def read_params(path: str) -> dict:
    """The actual parameter leaves of the run (after any ``scene.with_params``), as JSON values."""
    with open_h5(path) as f:
        return json.loads(f.attrs["params"]) if "params" in f.attrs else {}


def read_case_text(path: str) -> str | None:
    """The resolved case file (TOML text) stored in the run's HDF5 file, or None for older files."""
    with open_h5(path) as f:
        return str(f.attrs["case"]) if "case" in f.attrs else None


def read_validation(path: str) -> dict | None:
    with open_h5(path) as f:
        return json.loads(f["validation"].attrs["json"]) if "validation" in f else None
