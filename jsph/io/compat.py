"""Foreign files and concurrent runs: is this HDF5 file a jsph file of the same scene? Who writes it?

    check_jsph_file(path, scene=None, purpose="resume") -> dict
        The file exists, is HDF5, has the jsph layout (/time with >= 1 committed frame, /particles/
        position [F, N, d], the root attrs 'scene', 'jsph_version', 'n_fluid'); with ``scene`` given
        (a Scene, or a dict with name / n_particles / n_fluid / dim / kinds) also the same scene name,
        jsph version (major.minor), particle count, dimension, fluid count and the per-particle kind
        array (the layout [fluid | walls | bodies]). Raises ValidationError with ONE line that lists
        every difference, ``file`` vs ``this run``. Returns a summary of the file.
    RunLock(h5_path) / run_lock(h5_path)
        ``<h5_path>.lock`` holds {pid, host, started, argv} of the run writing the file; a second run
        is refused naming the first. A lock whose pid is dead (same host) is stale and taken over.
"""

from __future__ import annotations

import contextlib
import json
import os
import socket
import sys
import time

import numpy as np

from .._version import __version__
from ..checks import ValidationError

#: required datasets of a jsph output file
REQUIRED = ("time", "particles/position")


def _minor(version: str) -> str:
    return ".".join(str(version).split(".")[:2])


def _scene_facts(scene) -> dict:
    if isinstance(scene, dict):
        return dict(scene)
    p = scene.particles
    facts = {"scene": scene.name, "n_particles": int(p.n), "dim": int(np.asarray(p.position).shape[1])}
    nf = getattr(getattr(scene, "scheme", None), "n_fluid", None)
    if nf is not None:
        facts["n_fluid"] = int(nf)
    if getattr(p, "kind", None) is not None:
        facts["kind"] = np.asarray(p.kind)
    return facts


def _open(path: str, purpose: str):
    import h5py

    if not os.path.exists(path):
        raise ValidationError(f"{purpose}: {path!r} does not exist")
    from .journal import recover

    try:
        note = recover(path)  # a run killed inside a write: restore the last committed frame first
    except ValueError as e:
        raise ValidationError(f"{purpose}: {e}") from None
    if note:
        print(f"note: {note}", file=sys.stderr)
    if os.path.isdir(path):
        raise ValidationError(f"{purpose}: {path!r} is a directory, not an HDF5 file")
    if os.path.getsize(path) == 0:
        raise ValidationError(f"{purpose}: {path!r} is empty (0 bytes), not a jsph HDF5 file")
    if not h5py.is_hdf5(path):
        raise ValidationError(f"{purpose}: {path!r} is not an HDF5 file (no HDF5 signature)")
    try:
        from .hdf5 import open_h5

        return open_h5(path, "r")
    except OSError as e:
        raise ValidationError(f"{purpose}: cannot open {path!r} as HDF5 ({' '.join(str(e).split())[:120]})") from None


def check_jsph_file(path, scene=None, *, purpose: str = "resume") -> dict:
    """Check that ``path`` is a jsph output file (of ``scene``'s configuration); see module doc."""
    path = os.fspath(path)
    with _open(path, purpose) as f:
        if "time" in f and f["time"].shape[0] == 0 and "jsph_version" in f.attrs:
            raise ValidationError(f"{purpose}: {path!r} holds no complete frame (the run stopped before its first "
                                  "frame was written); rerun from the start")
        missing = [k for k in REQUIRED if k not in f]
        if missing:
            raise ValidationError(f"{purpose}: {path!r} is not a jsph output file (missing /{', /'.join(missing)}; "
                                  "a jsph file has /time and /particles/<field>)")
        n_frames = int(f["time"].shape[0])
        pos = f["particles/position"]
        if n_frames == 0 or pos.ndim != 3 or pos.shape[0] < n_frames:
            raise ValidationError(f"{purpose}: {path!r} holds no complete frame (time has {n_frames} entries, "
                                  f"particles/position has shape {pos.shape})")
        attrs = {k: (v.decode() if isinstance(v, bytes) else v) for k, v in f.attrs.items()}
        info = {"path": path, "n_frames": n_frames, "n_particles": int(pos.shape[1]), "dim": int(pos.shape[2]),
                "scene": str(attrs.get("scene", "")), "jsph_version": str(attrs.get("jsph_version", "")),
                "n_fluid": int(attrs["n_fluid"]) if "n_fluid" in attrs else None,
                "time": float(f["time"][n_frames - 1])}
        kind = f["particles/kind"][n_frames - 1] if "particles/kind" in f else None
    absent = [k for k in ("scene", "jsph_version") if not info[k]]
    if absent:
        raise ValidationError(f"{purpose}: {path!r} is not a jsph output file (root attrs {', '.join(absent)} missing)")
    if scene is None:
        return info
    want = _scene_facts(scene)
    diffs = []
    if info["scene"] != want.get("scene", info["scene"]):
        diffs.append(f"scene {info['scene']!r} vs {want['scene']!r}")
    if _minor(info["jsph_version"]) != _minor(want.get("jsph_version", __version__)):
        diffs.append(f"jsph version {info['jsph_version']} vs {want.get('jsph_version', __version__)}")
    for key, label in (("n_particles", "particles"), ("dim", "dimension"), ("n_fluid", "fluid particles")):
        if key in want and info[key] is not None and info[key] != want[key]:
            diffs.append(f"{label} {info[key]} vs {want[key]}")
    if kind is not None and "kind" in want and len(kind) == len(want["kind"]):
        changed = np.flatnonzero(np.asarray(kind) != np.asarray(want["kind"]))
        if changed.size:
            diffs.append(f"layout (particle kinds) differs at {changed.size} rows, first row {int(changed[0])}")
    if diffs:
        raise ValidationError(f"{purpose}: {path!r} is from a different configuration (file vs this run): "
                              + "; ".join(diffs) + "; use the original run's options or another file")
    return info


# -- one writer per output file -------------------------------------------------------------------

def lock_path(h5_path: str) -> str:
    return os.fspath(h5_path) + ".lock"


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def read_lock(h5_path: str) -> dict | None:
    try:
        with open(lock_path(h5_path)) as fh:
            return json.load(fh)
    except FileNotFoundError:
        return None
    except (OSError, ValueError):
        return {}  # being written or torn: treat as held by an unknown owner


class RunLock:
    """``<h5>.lock`` while a run writes ``h5`` (see module doc). ``acquire()`` / ``release()``."""

    def __init__(self, h5_path: str):
        self.h5_path = os.fspath(h5_path)
        self.path = lock_path(self.h5_path)
        self.held = False

    def _owner_text(self, owner: dict) -> str:
        if not owner:
            return "an unknown run (unreadable lock file)"
        started = time.strftime("%Y-%m-%d %H:%M:%S", time.localtime(owner.get("started", 0)))
        return f"pid {owner.get('pid')} on {owner.get('host')} (started {started}: {owner.get('argv', '')})"

    def acquire(self) -> RunLock:
        me = {"pid": os.getpid(), "host": socket.gethostname(), "started": time.time(),
              "argv": " ".join(sys.argv)[:200]}
        for _ in range(20):
            try:
                fd = os.open(self.path, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
            except FileExistsError:
                owner = read_lock(self.h5_path)
                if owner is None:
                    continue  # released meanwhile: try again
                if owner == {}:
                    time.sleep(0.05)  # a lock being written: read it once more
                    owner = read_lock(self.h5_path)
                    if owner is None:
                        continue
                if owner and owner.get("host") == me["host"] and owner.get("pid") == me["pid"]:
                    return self  # this process holds it already (e.g. the CLI around simulate): nested, not ours to free
                if owner and owner.get("host") == me["host"] and not _pid_alive(int(owner.get("pid", -1))):
                    stale = f"{self.path}.stale.{os.getpid()}"
                    with contextlib.suppress(FileNotFoundError):
                        os.rename(self.path, stale)  # one taker wins; the others retry and see its lock
                        os.remove(stale)
                    continue
                raise ValidationError(f"out: {self.h5_path!r} is being written by another run, "
                                      f"{self._owner_text(owner)}; wait for it to finish, choose another --out, "
                                      f"or delete {self.path!r} if that run is gone")
            with os.fdopen(fd, "w") as fh:
                json.dump(me, fh)
            self.held = True
            return self
        raise ValidationError(f"out: cannot take the lock {self.path!r} (it keeps changing owner)")

    def release(self):
        if self.held:
            owner = read_lock(self.h5_path)
            if owner and owner.get("pid") == os.getpid():
                with contextlib.suppress(FileNotFoundError):
                    os.remove(self.path)
            self.held = False

    def __enter__(self):
        return self.acquire()

    def __exit__(self, *exc):
        self.release()


def run_lock(h5_path: str) -> RunLock:
    """``with run_lock(path): ...`` -- hold ``path``'s writer lock for the block."""
    return RunLock(h5_path)
