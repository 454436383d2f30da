"""Crash-safe output: every change to a run's HDF5 file is committed twice, behind a commit marker.

HDF5 updates its metadata in place. A process killed (``kill -9``, the OOM killer, a power cut, a full
disk) while it writes a frame can leave a file whose metadata point past its end: opening it fails,
or the HDF5 library crashes the reader with SIGSEGV (seen in CI: "addr overflow ... eoa"), so the
frames already on disk would be lost with it. A writer therefore keeps a second copy, ``FILE.backup``,
and a marker ``FILE.commit`` (JSON, replaced atomically) and applies each change as

    marker = {dirty: main}   -> change FILE        -> fsync
    marker = {dirty: backup} -> same change on FILE.backup -> fsync
    marker = {dirty: null}

so at any instant at least one of the two files is complete and the marker names it.
``recover(FILE)`` (called before anything opens an existing file to resume or check it) replaces the
torn copy with the good one; it never touches a file whose writer is still alive (its run lock).
``Journal.finish()`` after a clean end removes the backup and the marker: only an interrupted run
leaves them (and the disk holds two copies only while a run is going).
"""

from __future__ import annotations

import contextlib
import json
import os
import shutil


def backup_path(path: str) -> str:
    return f"{path}.backup"


def marker_path(path: str) -> str:
    return f"{path}.commit"


def read_marker(path: str) -> dict | None:
    """The commit marker of ``path``, or None when there is none (a finished run, or an older jsph)."""
    try:
        with open(marker_path(path)) as fh:
            return json.load(fh)
    except FileNotFoundError:
        return None
    except (OSError, ValueError):
        return {"dirty": "main"}  # unreadable marker: the replace is atomic, so this is foreign damage


def _fsync(path: str):
    with open(path, "rb+") as fh:
        os.fsync(fh.fileno())


def _write_marker(path: str, dirty: str | None):
    tmp = marker_path(path) + ".tmp"
    with open(tmp, "w") as fh:
        json.dump({"dirty": dirty}, fh)
        fh.flush()
        os.fsync(fh.fileno())
    os.replace(tmp, marker_path(path))


def _copy(src: str, dst: str):
    tmp = dst + ".tmp"
    shutil.copyfile(src, tmp)
    _fsync(tmp)
    os.replace(tmp, dst)


def _writer_alive(path: str) -> bool:
    """Another live process holds the run lock of ``path`` (then its files are not ours to repair)."""
    import socket

    from .compat import _pid_alive, read_lock

    owner = read_lock(path)
    if owner is None:
        return False
    if owner == {}:
        return True  # a lock being written: someone is starting a run
    if owner.get("host") != socket.gethostname():
        return True
    pid = int(owner.get("pid", -1))
    return pid != os.getpid() and _pid_alive(pid)


def recover(path: str) -> str | None:
    """Make ``path`` whole again after an interrupted write; returns a note saying what was done (or None).

    Raises ValueError when the run died before its first frame was complete (nothing to recover)."""
    marker = read_marker(path)
    if marker is None or _writer_alive(path):
        return None
    dirty, backup = marker.get("dirty"), backup_path(path)
    if dirty == "main":
        if not os.path.exists(backup):
            raise ValueError(f"{path!r}: the run was interrupted while it created the file; nothing was "
                             "committed to resume from: rerun without --resume")
        _copy(backup, path)
        note = f"{path}: the last frame write was interrupted; restored the last committed frame from {backup}"
    elif dirty == "backup":
        _copy(path, backup)
        note = None
    else:
        return None
    _write_marker(path, None)
    return note


class Journal:
    """Applies changes to ``path`` and its backup in the order of the module doc (host side)."""

    def __init__(self, path: str, *, fresh: bool):
        self.path, self.backup = path, backup_path(path)
        if fresh:
            for p in (self.backup, marker_path(path)):
                with contextlib.suppress(FileNotFoundError):
                    os.remove(p)
            return
        recover(path)
        if not os.path.exists(self.backup) or read_marker(path) is None:
            _write_marker(path, "backup")
            _copy(path, self.backup)
            _write_marker(path, None)

    def commit(self, change):
        """``change(file_path)`` is applied to the main file, then to the backup; both stay whole across a kill."""
        _write_marker(self.path, "main")
        change(self.path)
        _fsync(self.path)
        _write_marker(self.path, "backup")
        change(self.backup)
        _fsync(self.backup)
        _write_marker(self.path, None)

    def finish(self):
        """After a clean end: drop the backup and the marker (nothing is left to recover)."""
        if read_marker(self.path) == {"dirty": None}:
            for p in (self.backup, marker_path(self.path)):
                with contextlib.suppress(FileNotFoundError):
                    os.remove(p)
