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
    import jax

    with jax.experimental.enable_x64():
        n = len(x)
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
    """Probes on the side wall (x = 0) of the hydrostatic tank at y = 0.2 H .. 0.8 H read
    rho0 g (H - y): within 1.5 % of rho0 g H (the SPH hydrostatic state at H/20 plus its
    start-up oscillation, measured 0.3-1 % at this size, docs/validation.md), sampled at the
    probe rate (probe_dt = 0.01 s: one sample per 0.01 s, not only per frame)."""
    from jsph.io.hdf5 import read_diagnostics, read_probes

    ys = (0.2, 0.5, 0.8)
    scene = jsph.make_scene("hydrostatic", dx=1 / 20, t_end=0.1, probes=";".join(f"0,{y}" for y in ys),
                            probe_dt=0.01)
    s = jsph.simulate(scene, out=str(tmp_path), n_frames=2, progress=False, png=False)
    pr = read_probes(s.h5_path)
    assert pr["points"].shape == (3, 2) and pr["pressure"].shape[1] == 3
    t = pr["time"]
    assert t[0] == 0.0 and t[-1] == pytest.approx(0.1, rel=1e-5)
    assert len(t) >= 10 and np.all(np.diff(t) > 0) and np.max(np.diff(t)) <= 0.01 * 1.01 + scene.dt
    want = 1000.0 * 9.81 * (1.0 - np.asarray(ys))
    err = np.abs(pr["pressure"] - want[None, :]).max() / (1000.0 * 9.81 * 1.0)
    assert err < 0.015, err
    assert len(read_diagnostics(s.h5_path)["time"]) == 3  # the per-frame series are unchanged
