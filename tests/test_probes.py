"""Pressure probes (``jsph/physics/probe.py``, the driver's probe rate, ``/diagnostics/probe_*``).

References: the interpolant's exactness properties (Shepard normalisation: exact for a constant
field whatever the particle distribution; exact for a linear field where the support is symmetric),
and the hydrostatic solution p = rho0 g (H - y) at probes on the tank's side wall."""

from __future__ import annotations

import numpy as np
import pytest

import jsph
from jsph.checks import ValidationError, parse_points
from jsph.kernels import KERNELS
from jsph.physics.probe import probe_pressure


def _lattice(n, dx, jitter=0.0, seed=0):
    g = (np.arange(n) + 0.5) * dx
    x = np.stack(np.meshgrid(g, g, indexing="ij"), -1).reshape(-1, 2)
    return x + jitter * dx * np.random.default_rng(seed).uniform(-1, 1, x.shape)


def _probe(points, x, p, h, fluid=None, rho=1000.0, dx=0.01):
    n = len(x)  # float64: x64 is on for the tests (conftest.py)
    return np.asarray(probe_pressure(np.asarray(points, np.float64), np.asarray(x, np.float64),
                                     np.asarray(p, np.float64), np.full(n, rho * dx * dx), np.full(n, rho),
                                     np.broadcast_to(np.asarray(h, np.float64), (n,)),
                                     np.ones(n, bool) if fluid is None else fluid, KERNELS["cubic"]()))


def test_constant_field_exact_on_disordered_variable_h_particles():
    """Shepard normalisation: a constant field is reproduced exactly (to round-off) for any
    positions and any per-particle h, also at a point whose support is cut by the boundary."""
    dx = 0.01
    x = _lattice(30, dx, jitter=0.3)
    h = 1.23 * dx * np.random.default_rng(1).uniform(0.8, 1.6, len(x))
    got = _probe([[0.15, 0.15], [0.0, 0.1], [0.3, 0.3]], x, np.full(len(x), 1234.5), h)
    np.testing.assert_allclose(got, 1234.5, rtol=1e-12)


def test_linear_field_exact_where_the_support_is_symmetric():
    """On a lattice, the support around a lattice-symmetric point is symmetric: a linear field
    is exact there (first moment zero). At a point on the boundary the one-sided support biases
    a field that varies ACROSS the boundary by the centroid offset (~0.4 h here), not one along it."""
    dx = 0.01
    x = _lattice(40, dx)
    p = 3.0 + 50.0 * x[:, 0] - 20.0 * x[:, 1]
    got = _probe([[0.2, 0.2], [0.155, 0.245]], x, p, 1.23 * dx)
    np.testing.assert_allclose(got, [3.0 + 50 * 0.2 - 20 * 0.2, 3.0 + 50 * 0.155 - 20 * 0.245], rtol=1e-12)
    # a wall at x = 0: p varies along the wall only -> exact; across it -> biased by the centroid offset
    along = _probe([[0.0, 0.2]], x, 100.0 * x[:, 1], 1.23 * dx)[0]
    across = _probe([[0.0, 0.2]], x, 100.0 * x[:, 0], 1.23 * dx)[0]
    assert along == pytest.approx(20.0, rel=1e-12)
    assert 0.2 * 1.23 * dx * 100 < across < 0.8 * 1.23 * dx * 100  # centroid of the cut support


def test_walls_do_not_contribute_and_dry_sensor_reads_zero():
    dx = 0.01
    x = _lattice(20, dx)
    fluid = x[:, 0] < 0.1
    p = np.where(fluid, 10.0, 1e6)  # wall rows carry extrapolated pressure: must not leak in
    got = _probe([[0.1, 0.1], [0.19, 0.1]], x, p, 1.23 * dx, fluid=fluid)
    np.testing.assert_allclose(got, [10.0, 0.0], rtol=1e-12)


def test_parse_points_errors():
    assert parse_points("0.1, 0.2; 0.3,0.4") == ((0.1, 0.2), (0.3, 0.4))
    assert parse_points("") == ()
    for bad, word in (("a,b", "cannot read"), ("1,2,3", "out of range"), ("nan,1", "out of range"),
                      ("1", "out of range")):
        with pytest.raises(ValidationError, match=f"probes: .*{word}"):
            parse_points(bad, 2)


def test_scene_refuses_probes_of_the_wrong_dimension():
    with pytest.raises(ValidationError, match="probes: point 1"):
        jsph.make_scene("hydrostatic", dx=1 / 10, probes="0.1,0.2,0.3")


def test_hydrostatic_wall_probes_and_probe_rate(tmp_path):
    """Probes on the side wall (x = 0) of the hydrostatic tank at y = 0.2, 0.5, 0.8 H, sampled every
    0.01 s (the probe rate, not the 2 frames) against rho0 g (H - y):
    * t = 0: the initial hydrostatic pressure varies along the wall only, where the cut support
      is symmetric, so the probe is exact up to the float32 pressure resolution (the EOS reads p
      from rho: c0^2 * eps * rho0 = 0.24 Pa = 2.4e-5 rho0 g H; bound 5e-5);
    * over 0.3 s: the start-up acoustic oscillation of the tank without the quiet start (issue 12: up to
      3 %; measured 2.5 % at H/20 and 1.8 % at H/40 with the uncorrected gradient) bounds each sample by
      4 % of rho0 g H; its time mean is the
      profile's bias (measured 0.53 / 0.26 / 0.08 % at both H/20 and H/40), bounded by 1 %."""
    from jsph.io.hdf5 import read_diagnostics, read_probes

    ys = np.asarray([0.2, 0.5, 0.8])
    scene = jsph.make_scene("hydrostatic", dx=1 / 20, t_end=0.3, probes=";".join(f"0,{y}" for y in ys),
                            probe_dt=0.01, quiet_start=False)  # t = 0 is then the analytic field
    s = jsph.simulate(scene, out=str(tmp_path), n_frames=2, progress=False, png=False)
    pr = read_probes(s.h5_path)
    np.testing.assert_array_equal(pr["points"], [[0.0, y] for y in ys])
    t = pr["time"]
    assert t[0] == 0.0 and t[-1] == pytest.approx(0.3, rel=1e-5)
    assert len(t) >= 25 and np.all(np.diff(t) > 0) and np.max(np.diff(t)) < 0.02  # ~every 0.01 s
    err = (pr["pressure"] - 1000.0 * 9.81 * (1.0 - ys)[None, :]) / (1000.0 * 9.81)
    assert np.abs(err[0]).max() < 5e-5, err[0]
    assert np.abs(err).max() < 0.04, np.abs(err).max()
    assert np.abs(err.mean(axis=0)).max() < 0.01, err.mean(axis=0)
    assert len(read_diagnostics(s.h5_path)["time"]) == 3  # the per-frame series are unchanged


def test_probes_at_frames_equal_a_numpy_shepard_sum_of_the_written_frames(tmp_path):
    """probe_dt = 0: one sample per frame, equal to the Shepard formula evaluated in NumPy on the
    frame the file holds (fluid rows only, each particle's own h) to float32 round-off."""
    from jsph.io.hdf5 import read_frame, read_probes
    from jsph.kernels import KERNELS

    pts = np.asarray([[0.0, 0.3], [0.5, 0.1], [0.7, 0.95]])
    scene = jsph.make_scene("hydrostatic", dx=1 / 12, t_end=0.05, probes=";".join(f"{x},{y}" for x, y in pts))
    s = jsph.simulate(scene, out=str(tmp_path), n_frames=3, progress=False, png=False)
    pr = read_probes(s.h5_path)
    assert len(pr["time"]) == 4
    kernel = KERNELS["cubic"]()
    for i in range(4):
        fr = read_frame(s.h5_path, i)
        f = fr["kind"] == 0
        x, p, v, h = fr["position"][f], fr["pressure"][f], fr["mass"][f] / fr["density"][f], fr["h"][f]
        r = np.linalg.norm(pts[:, None, :] - x[None], axis=2)
        w = np.asarray(kernel.w(r, h[None, :], 2)) * v[None, :]
        want = (w * p[None, :]).sum(1) / w.sum(1)
        assert pr["time"][i] == pytest.approx(fr["time"])
        np.testing.assert_allclose(pr["pressure"][i], want, rtol=2e-5, atol=1e-3 * 1000 * 9.81 * 1e-3)


def test_resume_continues_the_probe_series_bit_for_bit(tmp_path, monkeypatch):
    """A run stopped by an exception after frame 2 (the journal keeps the committed frames) and
    resumed writes the same probe samples as an uninterrupted run, bit for bit (the samples are
    taken after chunks of a fixed number of steps, so the resumed run samples at the same steps)."""
    import jsph.io.hdf5 as h5
    from jsph.io.hdf5 import read_probes

    def scene():
        return jsph.make_scene("hydrostatic", dx=1 / 12, t_end=0.06, probes="0,0.3;0.5,0.5", probe_dt=0.004)

    ref = jsph.simulate(scene(), out=str(tmp_path / "ref"), n_frames=4, progress=False, png=False)
    real = h5.FrameWriter.write
    calls = {"n": 0}

    def failing(self, *a, **k):
        calls["n"] += 1
        if calls["n"] == 4:  # frame 0, 1, 2 committed; the 4th write fails
            raise OSError("No space left on device")
        return real(self, *a, **k)

    monkeypatch.setattr(h5.FrameWriter, "write", failing)
    with pytest.raises(OSError):
        jsph.simulate(scene(), out=str(tmp_path / "cut"), n_frames=4, progress=False, png=False)
    monkeypatch.setattr(h5.FrameWriter, "write", real)
    jsph.simulate(scene(), out=str(tmp_path / "cut"), n_frames=4, progress=False, png=False, resume=True)
    a, b = read_probes(ref.h5_path), read_probes(str(tmp_path / "cut" / "hydrostatic.h5"))
    np.testing.assert_array_equal(a["time"], b["time"])
    np.testing.assert_array_equal(a["pressure"], b["pressure"])
