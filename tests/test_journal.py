"""Crash-safe output (``jsph/io/journal.py``): a write torn at any point leaves a whole file.

A torn HDF5 file is emulated by overwriting its middle with zeros (metadata and chunk pointers
gone: h5py cannot open it, or crashes), with the commit marker as the killed writer left it.
``recover`` must then restore the committed frames from the copy that was not being written,
bit for bit, and refuse to touch the files of a run that is still alive."""

from __future__ import annotations

import json
import os

import numpy as np
import pytest

from jsph.checks import ValidationError
from jsph.io import journal
from jsph.io.compat import check_jsph_file
from jsph.io.hdf5 import FrameWriter, read_frame

from test_io_watch import _Particles, _Scene


def _run(path, n):
    w = FrameWriter(str(path), _Scene(), xdmf=False, case_file=False)
    for k in range(n):
        w.write(_Particles(k), k * 1e-3, None)
    return w


def _tear(path):
    size = os.path.getsize(path)
    with open(path, "r+b") as fh:
        fh.seek(size // 4)
        fh.write(b"\0" * (size // 2))


def test_clean_end_removes_backup_and_marker(tmp_path):
    path = tmp_path / "fake.h5"
    w = _run(path, 3)
    assert os.path.exists(journal.backup_path(str(path)))
    assert journal.read_marker(str(path)) == {"dirty": None}
    w.close()
    assert not os.path.exists(journal.backup_path(str(path)))
    assert not os.path.exists(journal.marker_path(str(path)))
    assert read_frame(str(path), -1)["time"] == 2e-3


@pytest.mark.parametrize("torn", ["main", "backup"])
def test_torn_copy_is_restored_from_the_other(tmp_path, torn):
    path = str(tmp_path / "fake.h5")
    _run(path, 3)  # killed later: no close()
    want = read_frame(path, -1)
    journal._write_marker(path, torn)  # the writer was inside this copy's write when killed
    _tear(path if torn == "main" else journal.backup_path(path))
    note = journal.recover(path)
    assert (note is not None) == (torn == "main")
    assert journal.read_marker(path) == {"dirty": None}
    for p in (path, journal.backup_path(path)):
        got = read_frame(p, -1)
        for k, v in want.items():
            np.testing.assert_array_equal(got[k], v)
    w = FrameWriter(path, _Scene(), resume=True, xdmf=False, case_file=False)  # and the run goes on
    assert w.n == 3
    w.write(_Particles(3), 3e-3, None)
    w.close()
    assert read_frame(path, -1)["time"] == 3e-3


def test_check_recovers_before_opening(tmp_path):
    """``check_jsph_file`` (the entry of every --resume) repairs first, so a torn file never reaches h5py."""
    path = str(tmp_path / "fake.h5")
    _run(path, 2)
    journal._write_marker(path, "main")
    _tear(path)
    facts = check_jsph_file(path, purpose="resume")
    assert facts["n_frames"] == 2


def test_killed_while_creating_the_file(tmp_path):
    path = str(tmp_path / "fake.h5")
    with open(path, "wb") as fh:
        fh.write(b"\x89HDF\r\n\x1a\n" + b"\0" * 100)  # a file begun and never finished
    journal._write_marker(path, "main")
    with pytest.raises(ValidationError, match="interrupted while it created the file"):
        check_jsph_file(path, purpose="resume")


def test_live_writer_is_left_alone(tmp_path):
    """A marker that says 'main is being written' while the writer (pid 1 here) still holds the lock."""
    import socket

    path = str(tmp_path / "fake.h5")
    _run(path, 2)
    journal._write_marker(path, "main")
    with open(f"{path}.lock", "w") as fh:
        json.dump({"pid": 1, "host": socket.gethostname(), "started": 0, "argv": "jsph run"}, fh)
    before = open(journal.backup_path(path), "rb").read()
    assert journal.recover(path) is None
    assert journal.read_marker(path) == {"dirty": "main"}
    assert open(journal.backup_path(path), "rb").read() == before


def test_exception_inside_a_write_keeps_the_backup(tmp_path, monkeypatch):
    """A write that fails (disk full, a bug) leaves the marker dirty and the backup in place."""
    import jsph.io.hdf5 as h5

    path = str(tmp_path / "fake.h5")
    w = _run(path, 2)

    def boom(*a, **k):
        raise OSError("No space left on device")

    monkeypatch.setattr(h5, "_append_frame", boom)
    with pytest.raises(OSError):
        w.write(_Particles(2), 2e-3, None)
    w.close()  # the driver's clean-up: must not drop the only good copy
    assert journal.read_marker(path) == {"dirty": "main"}
    assert os.path.exists(journal.backup_path(path))
    journal.recover(path)
    assert read_frame(path, -1)["time"] == 1e-3


def test_resume_of_a_finished_run_makes_a_new_backup(tmp_path):
    path = str(tmp_path / "fake.h5")
    _run(path, 2).close()
    w = FrameWriter(path, _Scene(), resume=True, xdmf=False, case_file=False)
    assert os.path.exists(journal.backup_path(path)) and journal.read_marker(path) == {"dirty": None}
    w.write(_Particles(2), 2e-3, None)
    assert read_frame(journal.backup_path(path), -1)["time"] == 2e-3
    w.close()


WRITER = r"""
import sys
sys.path.insert(0, sys.argv[2])
from test_io_watch import _Particles, _Scene
from jsph.io.hdf5 import FrameWriter
w = FrameWriter(sys.argv[1], _Scene(), xdmf=False, case_file=False)
for k in range(100000):
    w.write(_Particles(k % 50), k * 1e-3, None)
"""


def test_kill9_at_random_moments_never_loses_a_committed_frame(tmp_path):
    """A real writer process (no JAX: frames every few ms, so most kills land inside a write) killed
    with SIGKILL at 12 random moments; after each, check + recover + read every frame: the file
    opens, and frame k still holds the data written for k (velocity == k mod 50)."""
    import random
    import signal
    import subprocess
    import sys
    import time

    import h5py

    rng = random.Random(1234)
    here = os.path.dirname(__file__)
    for trial in range(12):
        path = str(tmp_path / f"run{trial}.h5")
        p = subprocess.Popen([sys.executable, "-c", WRITER, path, here])
        t0 = time.monotonic()
        while not os.path.exists(journal.backup_path(path)) and time.monotonic() - t0 < 60:
            time.sleep(0.005)
        time.sleep(rng.uniform(0.05, 0.6))
        p.send_signal(signal.SIGKILL)
        p.wait()
        marker = journal.read_marker(path)
        try:
            check_jsph_file(path, purpose="resume")
        except ValidationError as e:  # killed before the first frame: the only acceptable refusal
            assert "no complete frame" in str(e) or "created the file" in str(e), (trial, marker, e)
            continue
        with h5py.File(path, "r") as f:
            n = f["time"].shape[0]
            v = f["particles/velocity"][:n, 0, 0]
        np.testing.assert_array_equal(v, np.arange(n) % 50, err_msg=f"trial {trial}, marker {marker}")
