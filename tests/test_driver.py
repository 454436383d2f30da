"""The host run loop and its HDF5 output.

* the file layout is the one documented in ``docs/output.md`` (the test reads that table);
* an interrupted run (an exception inside a diagnostic, or SIGKILL) leaves a readable file;
* a blow-up stops with a message naming step, time and particle count, keeping every good frame;
* neighbour-capacity overflow is recovered by reallocation with the same result as a run that
  never overflowed; the step is compiled once per run (no retracing between chunks).
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import re
import signal
import subprocess
import sys
import time

import h5py
import numpy as np
import pytest
from _frames import committed_frames
from conftest import run_quiet

import jsph
from jsph.io.compat import check_jsph_file
from jsph.io.hdf5 import read_config, read_diagnostics, read_frame
from jsph.neighbors import AbstractNeighborSearch
from jsph.run.flags import SimulationError

DOCS = os.path.join(os.path.dirname(__file__), "..", "docs", "output.md")


def _documented_layout():
    """{path: shape string} from the table in docs/output.md, e.g. '/particles/position': '[F, N, d]'."""
    rows = {}
    with open(DOCS) as f:
        for ln in f:
            m = re.match(r"\|\s*`(/[^`]+)`\s*\|\s*(\[[^\]]*\])?", ln)
            if m:
                rows[m.group(1)] = m.group(2) or ""
    return rows


@pytest.fixture(scope="module")
def hydro_run(tmp_path_factory):
    """A short hydrostatic run (fluid + walls), 4 frames."""
    out = str(tmp_path_factory.mktemp("hydro"))
    scene = jsph.make_scene("hydrostatic", dx=1 / 10, time_step="fixed")
    summary = run_quiet(scene, out, t_end=12 * scene.dt, n_frames=3)
    return scene, summary


def test_layout_matches_docs(hydro_run):
    scene, summary = hydro_run
    layout = _documented_layout()
    assert "/time" in layout and "/particles/position" in layout, "docs/output.md table not found"
    n, d = scene.particles.n, scene.particles.dim
    with h5py.File(summary.h5_path, "r") as f:
        n_frames = f["time"].shape[0]
        assert n_frames == 4
        sizes = {"F": n_frames, "N": n, "d": d}
        for path, shape in layout.items():
            if "<" in path:  # '/diagnostics/<name>'
                continue
            if path == "/validation":
                assert "json" in f["validation"].attrs
                continue
            assert path in f, f"{path} documented but missing"
            want = tuple(sizes[s.strip()] for s in shape.strip("[]").split(","))
            assert f[path].shape == want, (path, f[path].shape, want)
        # every field the issue names, and nothing undocumented
        for k in f["particles"]:
            assert f"/particles/{k}" in layout, f"/particles/{k} written but not documented"
        for k in ("position", "velocity", "density", "pressure", "mass", "h", "material", "kind"):
            assert k in f["particles"]
        for k, ds in f["diagnostics"].items():
            assert ds.shape == (n_frames,), k
        for k in ("kinetic_energy", "total_mass", "pressure_rms_error"):
            assert k in f["diagnostics"]
        # root attributes
        for a in ("config", "jsph_version", "scene", "dt", "n_fluid"):
            assert a in f.attrs, a
        assert f.attrs["jsph_version"] == jsph.__version__
        assert f.attrs["scene"] == "hydrostatic"
        assert f.attrs["dt"] == pytest.approx(scene.dt)
        config = json.loads(f.attrs["config"])
        assert config == json.loads(json.dumps(scene.options)), (
            "config is the full resolved scene configuration"
        )
        # kinds: 0 fluid first, then 1 wall; n_fluid attr consistent
        kind = f["particles/kind"][0]
        nf = int(f.attrs["n_fluid"])
        assert set(np.unique(kind)) == {0, 1}
        assert np.all(kind[:nf] == 0) and np.all(kind[nf:] == 1)
        t = f["time"][:]
        assert t[0] == 0.0 and np.all(np.diff(t) > 0)
        assert t[-1] == pytest.approx(summary.t_end)
        val = json.loads(f["validation"].attrs["json"])
    assert set(val) == set(summary.validation)
    # the reading helpers
    fr = read_frame(summary.h5_path, -1)
    assert fr["position"].shape == (n, d) and fr["time"] == pytest.approx(summary.t_end)
    diag = read_diagnostics(summary.h5_path)
    assert len(diag["time"]) == 4 and len(diag["kinetic_energy"]) == 4
    assert read_config(summary.h5_path)["dx"] == pytest.approx(scene.options["dx"])


def test_summary_fields(hydro_run):
    scene, s = hydro_run
    assert s.n_particles == scene.particles.n and s.n_fluid == scene.scheme.n_fluid
    assert s.n_steps == 12 and s.stopped is None
    text = "\n".join(s.lines())
    for w in ("particles", "steps", "wall time", "particle-steps/s", "validation"):
        assert w in text


def test_compiled_once_per_run(tmp_path, monkeypatch):
    """Equal chunks -> the scan chunk is traced once for a whole run (no retracing per frame)."""
    from jsph.driver import chunk

    calls = []
    orig = chunk.kick_drift_kick

    def counting(*a, **k):
        calls.append(1)
        return orig(*a, **k)

    monkeypatch.setattr(chunk, "kick_drift_kick", counting)
    scene = jsph.make_scene("taylor_green", dx=1 / 13)  # a size no other test compiles
    s = run_quiet(scene, str(tmp_path), t_end=24 * scene.dt, n_frames=6)
    assert s.n_reallocations == 0
    assert len(calls) <= 2, f"traced {len(calls)} times (init + one chunk expected)"


# ---------------------------------------------------------------- interruption
def test_exception_in_diagnostics_leaves_readable_file(tmp_path):
    scene = jsph.make_scene("taylor_green", dx=1 / 12)
    n_calls = []

    def diagnostics(frame):
        n_calls.append(1)
        if len(n_calls) == 4:
            raise RuntimeError("boom in diagnostics")
        return scene.diagnostics(frame)

    bad = dataclasses.replace(scene, diagnostics=diagnostics)
    with pytest.raises(RuntimeError, match="boom"):
        run_quiet(bad, str(tmp_path), t_end=20 * scene.dt, n_frames=10)
    path = tmp_path / "taylor_green.h5"
    with h5py.File(path, "r") as f:
        n_t = f["time"].shape[0]
        n_d = {k: ds.shape[0] for k, ds in f["diagnostics"].items()}
        n_p = {k: ds.shape[0] for k, ds in f["particles"].items()}
        assert n_t >= 3
        good = min([n_t, *n_d.values(), *n_p.values()])
        assert good == 3, "the three frames before the failure are complete"
        assert np.all(np.isfinite(f["particles/position"][:good]))
        assert np.all(np.diff(f["time"][:good]) > 0)


def test_exception_in_diagnostics_leaves_consistent_lengths(tmp_path):
    """A diagnostic that fails on a frame leaves no trace of that frame: every dataset has F entries."""
    scene = jsph.make_scene("taylor_green", dx=1 / 12)

    def diagnostics(frame):
        if frame["time"] > 0:
            raise RuntimeError("boom")
        return scene.diagnostics(frame)

    with pytest.raises(RuntimeError):
        run_quiet(
            dataclasses.replace(scene, diagnostics=diagnostics), str(tmp_path), t_end=4 * scene.dt, n_frames=2
        )
    d = read_diagnostics(str(tmp_path / "taylor_green.h5"))
    assert all(len(v) == len(d["time"]) for v in d.values())


def test_killed_run_leaves_readable_file(tmp_path):
    """SIGKILL a CLI run after a few frames: the file opens and every complete frame is readable."""
    out = tmp_path / "k"
    cmd = [
        sys.executable,
        "-m",
        "jsph.cli",
        "run",
        "taylor_green",
        "--dx",
        str(1 / 16),
        "--t-end",
        "50",
        "--frames",
        "5000",
        "--out",
        str(out),
        "--no-progress",
    ]
    env = {**os.environ, "HDF5_USE_FILE_LOCKING": "FALSE",
           "JSPH_COMPILE_CACHE": "0"}  # no persistent cache (jaxlib 0.10.1 can crash writing one: compile_cache.py)
    proc = subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    path = out / "taylor_green.h5"
    deadline = time.time() + 240
    n_seen = 0
    try:
        while time.time() < deadline and proc.poll() is None:
            time.sleep(0.5)
            n_seen = committed_frames(path)  # never opens the file being written (tests/_frames.py)
            if n_seen >= 4:
                break
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=30)
    assert n_seen >= 4, "the run did not write frames in time"
    check_jsph_file(path, purpose="resume")  # what --resume does first: repairs a write torn by the kill
    with h5py.File(path, "r") as f:
        n_t = f["time"].shape[0]
        good = min(
            [n_t]
            + [ds.shape[0] for ds in f["particles"].values()]
            + [ds.shape[0] for ds in f["diagnostics"].values()]
        )
        assert good >= 4
        x = f["particles/position"][:good]
        assert np.all(np.isfinite(x))
        assert np.all(np.diff(f["time"][:good]) > 0)
        assert json.loads(f.attrs["config"])["dx"] == pytest.approx(1 / 16)


# ---------------------------------------------------------------- blow-up
_BLOWUP = re.compile(
    r"blow-up at step (\d+) \(t = ([-+\d.eE]+)\): (.+), (\d+) particles affected; "
    r"frames up to t = ([-+\d.eE]+) are in (.+)$"
)


def _check_blowup(summary, scene, dt):
    assert summary.stopped, "the run should have stopped"
    m = _BLOWUP.match(summary.stopped)
    assert m, summary.stopped
    step, t, what, count, t_good = (
        int(m.group(1)),
        float(m.group(2)),
        m.group(3),
        int(m.group(4)),
        float(m.group(5)),
    )
    assert step >= 1 and count >= 1
    assert t == pytest.approx(step * dt, rel=1e-4)
    assert t_good < t
    assert any(w in what for w in ("non-finite", "left the domain", "density"))
    with h5py.File(summary.h5_path, "r") as f:
        times = f["time"][:]
        x = f["particles/position"][:]
        rho = f["particles/density"][:]
        nf = int(f.attrs["n_fluid"])
    assert times[-1] == pytest.approx(t_good, rel=1e-5)
    assert np.all(np.isfinite(x)) and np.all(np.isfinite(rho)), "only good frames are on disk"
    assert summary.validation is None
    return step, what, count, nf


def test_blowup_huge_gravity_stops_with_message(tmp_path):
    scene = jsph.make_scene("hydrostatic", dx=1 / 10, time_step="fixed")
    bad = scene.with_params(gravity=[0.0, -1e4])
    s = run_quiet(bad, str(tmp_path), t_end=200 * scene.dt, n_frames=20)
    _, _what, count, nf = _check_blowup(s, bad, scene.dt)
    assert count <= nf
    with h5py.File(s.h5_path, "r") as f:
        assert f["time"].shape[0] >= 2, "the frames before the blow-up are kept"


def test_blowup_absurd_dt_stops_and_raises(tmp_path):
    scene = jsph.make_scene("taylor_green", dx=1 / 12, shifting=False, time_step="fixed")
    bad = dataclasses.replace(scene, dt=scene.dt * 100)
    s = run_quiet(bad, str(tmp_path / "a"), t_end=400 * bad.dt, n_frames=40)
    step, _, _, _ = _check_blowup(s, bad, bad.dt)
    assert step < 400
    with pytest.raises(SimulationError, match=r"blow-up at step \d+ \(t = "):
        run_quiet(bad, str(tmp_path / "b"), t_end=400 * bad.dt, n_frames=40, raise_on_blowup=True)
    # the file of the raising run is closed and readable too
    with h5py.File(tmp_path / "b" / "taylor_green.h5", "r") as f:
        assert f["time"].shape[0] >= 1


# ---------------------------------------------------------------- neighbour overflow
def _allocate_with(monkeypatch, **kw):
    orig = AbstractNeighborSearch.allocate

    def allocate(self, position, h, **k):
        return orig(self, position, h, **{**k, **kw})

    monkeypatch.setattr(AbstractNeighborSearch, "allocate", allocate)


def _final(path):
    with h5py.File(path, "r") as f:
        return {k: f["particles"][k][:] for k in ("position", "velocity", "density")}, f["time"][:]


@pytest.fixture(scope="module")
def reference_tgv(tmp_path_factory):
    """A float64 TGV run whose neighbour list never overflows (K with 3x slack)."""
    mp = pytest.MonkeyPatch()
    _allocate_with(mp, slack=3.0)
    try:
        out = str(tmp_path_factory.mktemp("ref"))
        scene = jsph.make_scene("taylor_green", dx=1 / 16, dtype="float64")
        s = run_quiet(scene, out, t_end=60 * scene.dt, n_frames=6)
    finally:
        mp.undo()
    assert s.n_reallocations == 0
    return scene, s


@pytest.mark.parametrize(
    "how",
    [
        pytest.param({"max_neighbors": 3}, id="tiny_K"),
        pytest.param({"slack": 1.0}, id="no_slack"),
    ],
)
def test_overflow_recovered_same_result(how, reference_tgv, tmp_path, monkeypatch):
    """K too small from the start (tiny_K), or exactly the initial maximum so that the first count
    increase mid-run overflows (no_slack): the driver reallocates and reruns the chunk; frames are
    the same as in the run that never overflowed."""
    scene, ref = reference_tgv
    _allocate_with(monkeypatch, **how)
    s = run_quiet(scene, str(tmp_path), t_end=60 * scene.dt, n_frames=6)
    assert s.n_reallocations >= 1
    assert s.stopped is None and s.n_steps == ref.n_steps
    a, ta = _final(s.h5_path)
    b, tb = _final(ref.h5_path)
    np.testing.assert_array_equal(ta, tb)
    print(
        f"overflow {how}: {s.n_reallocations} reallocation(s); max |diff| vs never-overflowed run: "
        + ", ".join(f"{k} {np.abs(a[k] - b[k]).max():.1e}" for k in a)
    )
    for k in a:
        # K differs, so the pair sums are added in another order: round-off only
        np.testing.assert_allclose(a[k], b[k], rtol=1e-11, atol=1e-11, err_msg=k)


def test_start_state_outgrowing_host_counts_is_rebuilt(reference_tgv, tmp_path, monkeypatch):
    """Host counts below the device build's (never the case, ``_host_counts`` has a margin; forced here): the
    start state's own build overflows, so the run's start reallocates from a measured search and recomputes
    the start state before any step; frames as in the run that never overflowed."""
    from jsph.neighbors._cell_list import AbstractCellList

    scene, ref = reference_tgv
    _allocate_with(monkeypatch, slack=3.0)
    monkeypatch.setattr(AbstractCellList, "_host_counts", lambda self, x, h: np.ones(len(x), np.int32))
    s = run_quiet(scene, str(tmp_path), t_end=60 * scene.dt, n_frames=6)
    assert s.n_reallocations == 1 and s.stopped is None and s.n_steps == ref.n_steps
    a, _ = _final(s.h5_path)
    b, _ = _final(ref.h5_path)
    for k in a:  # K differs (3 from the forced counts, then grown from the measured ones): round-off only
        np.testing.assert_allclose(a[k], b[k], rtol=1e-11, atol=1e-11, err_msg=k)


def test_overflow_mid_run_by_compression(tmp_path):
    """Two fluid blocks driven into each other compress the fluid: neighbour counts grow past the
    allocated K during the run; the run reallocates and finishes without a blow-up."""
    scene = jsph.make_scene("taylor_green", dx=1 / 20, shifting=False, c0=2.0, dtype="float64", alpha=0.5)
    p = scene.particles
    x = np.asarray(p.position)
    v = np.zeros_like(x)
    v[:, 0] = np.where(x[:, 0] < 0.5, 1.0, -1.0) * np.sin(np.pi * x[:, 1]) ** 2  # converging in the middle
    import equinox as eqx
    import jax.numpy as jnp

    p = eqx.tree_at(lambda s_: s_.velocity, p, jnp.asarray(v))
    # the default slack 1.25 (the TGV scene asks for 1.5): the compression must outgrow the initial K mid-run
    sc = dataclasses.replace(scene, particles=p, neighbor_slack=1.25).with_params(background_pressure=0.0)
    s = run_quiet(sc, str(tmp_path), t_end=0.06, n_frames=6)
    assert s.stopped is None
    assert s.n_reallocations >= 1
    with h5py.File(s.h5_path, "r") as f:
        rho = f["particles/density"][:]
    assert rho.max() > 1.1 * rho[0].max(), "the fluid was compressed"
    assert math.isfinite(float(rho.max()))


# ---------------------------------------------------------------- resume
def _frames(path):
    with h5py.File(path, "r") as f:
        return f["time"][:], {k: f["particles"][k][:] for k in f["particles"]}


@pytest.mark.parametrize("time_step", ["fixed", "adaptive"])
def test_resume_continues_bit_for_bit(tmp_path, time_step):
    """A run stopped half-way and resumed from its file equals the uninterrupted run exactly: every frame
    stores the restart state (acceleration, dt, step, neighbour reference positions and capacities)."""
    scene = jsph.make_scene("taylor_green", dx=1 / 12, time_step=time_step)
    t_end = 16 * scene.dt
    full = run_quiet(scene, str(tmp_path / "full"), t_end=t_end, n_frames=8)
    run_quiet(scene, str(tmp_path / "cut"), t_end=t_end / 2, n_frames=4)
    res = run_quiet(scene, str(tmp_path / "cut"), t_end=t_end, n_frames=8, resume=True)
    assert res.stopped is None and full.stopped is None
    assert res.n_steps == full.n_steps, "the summary counts every step of the run, before and after the resume"
    assert any("resumed from step" in line for line in res.lines())
    t_a, a = _frames(full.h5_path)
    t_b, b = _frames(res.h5_path)
    np.testing.assert_array_equal(t_a, t_b)
    for k in a:
        np.testing.assert_array_equal(a[k], b[k], err_msg=k)
    assert not np.array_equal(a["position"][0], a["position"][-1]), "the particles moved"


def test_resume_without_previous_run_is_an_error(tmp_path):
    scene = jsph.make_scene("taylor_green", dx=1 / 12)
    with pytest.raises(ValueError, match="resume"):
        run_quiet(scene, str(tmp_path), t_end=4 * scene.dt, resume=True)


# ---------------------------------------------------------------- time stepping
def test_frames_land_on_output_times_and_run_ends_at_t_end(tmp_path):
    """Adaptive dt: the step that reaches a frame time is shortened to end there (no overshoot of t_end)."""
    scene = jsph.make_scene("taylor_green", dx=1 / 12)
    t_end = 0.0123  # not a multiple of any step
    s = run_quiet(scene, str(tmp_path), t_end=t_end, n_frames=5)
    t, _ = _frames(s.h5_path)
    np.testing.assert_allclose(t, t_end * np.arange(6) / 5, rtol=1e-6, atol=0)
    assert s.t_end == pytest.approx(t_end, rel=1e-6)
    with h5py.File(s.h5_path, "r") as f:
        dts = f["diagnostics/dt"][1:]
    assert np.all(dts > 0)


def test_summary_separates_compilation_from_time_stepping(tmp_path):
    """RunSummary: compile_time (jax.monitoring compile events in the run) and the part of it inside the
    step chunks; the particle-step rate uses the stepping alone. A second run of the same scene in the
    same process reuses the compiled chunk: its chunks compile nothing."""
    scene = jsph.make_scene("hydrostatic", dx=0.125, t_end=0.01)
    a = jsph.simulate(scene, out=str(tmp_path / "a"), progress=False, png=False, n_frames=2)
    assert a.compile_time > 0 and 0 < a.compute_compile_time <= a.compile_time
    assert a.compute_compile_time <= a.compute_time and a.stepping_time == a.compute_time - a.compute_compile_time
    assert a.particle_steps_per_s == pytest.approx(a.n_particles * a.n_steps / a.stepping_time, rel=1e-6)
    assert "of which compiling" in a.lines()[1]
    b = jsph.simulate(scene, out=str(tmp_path / "b"), progress=False, png=False, n_frames=2)
    assert b.compute_compile_time < 0.1 * a.compute_compile_time, (a.compute_compile_time, b.compute_compile_time)


def test_bad_neighbor_slack_is_a_one_line_error(tmp_path):
    scene = dataclasses.replace(jsph.make_scene("taylor_green", dx=1 / 16), neighbor_slack=0.5)
    with pytest.raises(ValueError) as e:
        run_quiet(scene, str(tmp_path), t_end=3 * scene.dt, n_frames=1)
    assert str(e.value).startswith("neighbor_slack: must be >= 1, got 0.5"), str(e.value)
