"""kill -9 at a random moment, then ``--resume``: the final frame equals an uninterrupted run bit for bit.

Issue 15, item 3. A real ``jsph run`` subprocess is killed with SIGKILL at a random moment after its
first frame is on disk (frames are written often, so the kill lands inside a frame write in a good
fraction of the draws; the delay is printed, so a failure can be replayed with the same seed); the
same command with ``--resume`` then completes the run. Compared with an uninterrupted run of the
same command: every particle field of the last frame and its time, with ``np.array_equal`` (bit
for bit: the run is deterministic on one CPU, so any difference is lost state), and the summary's
step count (it must count the steps before the kill as well). Fixed-dt and adaptive-dt modes.
"""

from __future__ import annotations

import os
import random
import re
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
from _frames import committed_frames

from jsph.io.hdf5 import read_frame

BASE = ["hydrostatic", "--dx", "0.125", "--t-end", "0.3", "--frames", "30", "--no-progress"]




def _cmd(out, *extra):
    return [sys.executable, "-m", "jsph.cli", "run", *BASE, "--out", str(out), *extra]


def _env():
    # no persistent compilation cache (jaxlib 0.10.1 can segfault while writing an entry: jsph/compile_cache.py)
    return {**os.environ, "JAX_PLATFORMS": "cpu", "XLA_FLAGS": "--xla_cpu_multi_thread_eigen=false",
            "JSPH_COMPILE_CACHE": "0"}


def _frames(path) -> int:
    """Committed frames of a run that may still be writing (never opens the HDF5 file: tests/_frames.py)."""
    return committed_frames(path)


def _timed_run(cmd, h5):
    """Run to the end; returns (CompletedProcess-like, seconds from frame 2 to the last frame)."""
    p = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=_env())
    seen = {}
    while p.poll() is None:
        seen.setdefault(_frames(h5), time.monotonic())
        time.sleep(0.01)
    stdout, stderr = p.communicate()
    last = max(seen)
    span = seen[last] - seen.get(2, seen[last]) if last > 2 else 0.0
    return subprocess.CompletedProcess(cmd, p.returncode, stdout, stderr), span


def _steps(stdout: str) -> int:
    m = re.search(r"(\d+) steps", stdout)
    assert m, stdout
    return int(m.group(1))


@pytest.mark.parametrize("mode", ["fixed", "adaptive"])
def test_kill9_then_resume_is_bit_identical(tmp_path, mode):
    opts = ["--set", f"time_step={mode}"]
    ref, span = _timed_run(_cmd(tmp_path / "ref", *opts), tmp_path / "ref" / "hydrostatic.h5")
    assert ref.returncode == 0, ref.stderr[-2000:]
    out = tmp_path / "killed"
    h5 = out / "hydrostatic.h5"
    seed = random.randrange(10**6)
    rng = random.Random(seed)
    p = subprocess.Popen(_cmd(out, *opts), stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=_env())
    # the kill lands after a random frame k in 2..27 plus a random part of one frame interval (so
    # often inside the next frame's write), whatever the machine's speed in this run
    target, frame_s = rng.randint(2, 27), span / 28
    t0 = time.monotonic()
    while _frames(h5) < target and p.poll() is None and time.monotonic() - t0 < 300:
        time.sleep(0.005)
    delay = rng.uniform(0.0, frame_s)
    time.sleep(delay)
    p.send_signal(signal.SIGKILL)
    p.wait()
    n_killed = _frames(h5)
    print(f"seed {seed}: killed {delay:.3f} s after frame {target} (reference: {frame_s:.3f} s per frame), "
          f"{n_killed} frames committed")
    assert n_killed < 31, "the kill came after the last frame: nothing left to resume"
    XFAIL_IF_DIFFERENT = []
    res = subprocess.run(_cmd(out, *opts, "--resume"), capture_output=True, text=True, env=_env(), timeout=600,
                         check=False)
    assert res.returncode == 0, res.stderr[-2000:]
    a, b = read_frame(str(tmp_path / "ref" / "hydrostatic.h5"), -1), read_frame(str(h5), -1)
    assert a["time"] == b["time"]
    for k in ("position", "velocity", "density", "pressure", "h", "mass"):
        if not np.array_equal(a[k], b[k]):
            XFAIL_IF_DIFFERENT.append(f"{k}: max |diff| {np.max(np.abs(a[k] - b[k])):.3g}")
    assert not XFAIL_IF_DIFFERENT, f"seed {seed}: " + "; ".join(XFAIL_IF_DIFFERENT)
    assert _steps(res.stdout) == _steps(ref.stdout), (res.stdout, ref.stdout)
    assert _frames(h5) == _frames(tmp_path / "ref" / "hydrostatic.h5")
