"""A run's HDF5 file can be read by another process while the run writes it (a notebook
watching a run): the writer opens the file per frame only, and a reader that keeps it open does
not stop the writer."""

from __future__ import annotations

import dataclasses
import subprocess
import sys
import time

import h5py
import numpy as np

from jsph.io.hdf5 import FrameWriter, read_diagnostics, read_frame

N_FRAMES = 40


@dataclasses.dataclass
class _Params:
    alpha: np.ndarray


class _Layout:
    def describe(self):
        return [{"name": "fluid", "rows": [0, 50]}, {"name": "walls", "rows": [50, 60]}]


@dataclasses.dataclass
class _Scheme:
    """What FrameWriter reads of a scheme: n_fluid, describe(), layout.describe()."""

    n_fluid: int
    layout: _Layout = dataclasses.field(default_factory=_Layout)

    def describe(self):
        return ["fake stage"]


@dataclasses.dataclass
class _Scene:
    name: str = "fake"
    options: dict = dataclasses.field(default_factory=lambda: {"dx": 0.1})
    params: _Params = dataclasses.field(default_factory=lambda: _Params(np.float32(0.1)))
    scheme: _Scheme = dataclasses.field(default_factory=lambda: _Scheme(50))
    dt: float = 1e-3
    stepper: str = "FixedStep(dt=1e-3)"


class _Particles:
    def __init__(self, k):
        rng = np.random.default_rng(k)
        n = 60
        self.position = rng.uniform(size=(n, 2)).astype(np.float32)
        self.velocity = np.full((n, 2), k, np.float32)
        self.density = np.full(n, 1000.0 + k, np.float32)
        self.pressure = np.zeros(n, np.float32)
        self.mass = np.ones(n, np.float32)
        self.h = np.full(n, 0.1, np.float32)
        self.material = np.zeros(n, np.int32)
        self.kind = np.r_[np.zeros(50), np.ones(10)].astype(np.int32)


READER = r"""
import sys, time, h5py
path, plain = sys.argv[1], sys.argv[2] == "plain"
if not plain:
    from jsph.io.hdf5 import read_frame
print("ready", flush=True)
seen, errors, t0 = [], [], time.time()
while time.time() - t0 < 60:
    try:
        if plain:  # what a user types in a notebook: h5py.File(path) and read
            with h5py.File(path, "r") as f:
                n = len(f["time"])
                if n:
                    v = f["particles/velocity"][n - 1]
                    assert (v == round(f["time"][n - 1] * 1000)).all(), "frame data matches its time"
        else:
            fr = read_frame(path, -1)
            n = int(round(fr["time"] * 1000)) + 1
            assert (fr["velocity"] == n - 1).all()
        seen.append(n)
    except (OSError, KeyError, IndexError) as e:  # not created yet / no frame committed yet / being written
        errors.append(type(e).__name__)
    if seen and seen[-1] >= %d:
        break
    time.sleep(0.01)
print(max(seen) if seen else -1, len(set(seen)))
""" % N_FRAMES


def _write_frames(path, delay=0.02, **kw):
    w = FrameWriter(str(path), _Scene(), **kw)
    for k in range(N_FRAMES):
        w.write(_Particles(k), k * 1e-3, None)
        time.sleep(delay)
    w.close()


def test_reader_process_during_writes(tmp_path):
    path = tmp_path / "fake.h5"
    readers = [subprocess.Popen([sys.executable, "-c", READER, str(path), mode], stdout=subprocess.PIPE, text=True)
               for mode in ("plain", "helper")]
    for r in readers:
        assert r.stdout.readline().strip() == "ready"
    _write_frames(path)
    for r in readers:
        out, _ = r.communicate(timeout=120)
        last, distinct = (int(v) for v in out.split())
        assert r.returncode == 0
        assert last == N_FRAMES, "the reader saw the last frame"
        assert distinct > 3, "the reader saw the file grow while it was written"
    fr = read_frame(str(path), -1)
    assert np.all(fr["velocity"] == N_FRAMES - 1)
    assert len(read_diagnostics(str(path))["kinetic_energy"]) == N_FRAMES


def test_reader_holding_file_open_does_not_stop_writer(tmp_path):
    path = tmp_path / "fake.h5"
    _write_frames(path, delay=0.0)  # the file exists with N frames
    hold = subprocess.Popen([sys.executable, "-c", f"import h5py, time; f = h5py.File({str(path)!r}, 'r'); "
                             "print('open', flush=True); time.sleep(30)"], stdout=subprocess.PIPE, text=True)
    try:
        assert hold.stdout.readline().strip() == "open"
        w = FrameWriter(str(path), _Scene(), resume=True)
        t0 = time.monotonic()
        w.write(_Particles(N_FRAMES), N_FRAMES * 1e-3)
        w.close()
        assert time.monotonic() - t0 < 30, "the writer went on while the reader held the file"
    finally:
        hold.kill()
        hold.wait()
    with h5py.File(path, "r") as f:
        assert len(f["time"]) == N_FRAMES + 1 and f["particles/velocity"][N_FRAMES][0, 0] == N_FRAMES


def test_extra_state_arrays_are_stored(tmp_path):
    path = tmp_path / "fake.h5"
    w = FrameWriter(str(path), _Scene())
    for k in range(3):
        w.write(_Particles(k), k * 1e-3, None, dt=1e-3 * (k + 1), acceleration=np.full((60, 2), k, np.float32))
    with h5py.File(path, "r") as f:
        np.testing.assert_array_equal(f["state/dt"][:], [1e-3, 2e-3, 3e-3])
        assert f["state/acceleration"].shape == (3, 60, 2)
    assert "acceleration" in open(str(path)[:-3] + ".xdmf").read()
