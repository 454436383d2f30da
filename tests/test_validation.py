"""Validation at small resolution against ``../shared/reference`` (analytic solutions, experiments).

Tolerances are set from measured errors with a margin (numbers in docs/validation.md), and are
tight enough that a broken solver fails: the Taylor-Green and Poiseuille cases also run a
deliberately wrong viscosity and check that it FAILS the same tolerance (a test of the test).
Higher resolutions, tables and plots: ``experiments/validate_*.py``.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import needs_reference, run_quiet

import jsph
from jsph.io.hdf5 import read_diagnostics, read_frame

pytestmark = needs_reference

# ---------------------------------------------------------------- Taylor-Green (Re = 100)
#: dx = 1/20, t = 0.5: measured u_max error 7.5 % (noisy: one particle's speed), mode amplitude 4.2 %
#: low at t = 0.5, fitted decay rate 9.6 % too fast (dissipation of the particle disorder, see
#: docs/validation.md); viscosity x1.5 gives 15-20 % / 60 %.
TGV = {"dx": 1 / 20, "t_end": 0.5, "umax_max": 0.12, "amp_max": 0.08, "rate": 0.20}


def _tgv_errors(outdir, viscosity_factor=1.0):
    scene = jsph.make_scene("taylor_green", dx=TGV["dx"], t_end=TGV["t_end"])
    if viscosity_factor != 1.0:
        scene = scene.with_params(viscosity=scene.params.viscosity * viscosity_factor)
    s = run_quiet(scene, outdir, n_frames=10)
    assert s.stopped is None
    return s.validation


def _tgv_passes(v):
    return (
        v["umax_rel_error_max"] < TGV["umax_max"]
        and v["amplitude_rel_error_max"] < TGV["amp_max"]
        and v["decay_rate_rel_error"] < TGV["rate"]
    )


def test_taylor_green_decay(tmp_path):
    v = _tgv_errors(str(tmp_path))
    print("\nTGV dx=1/20:", v)
    assert v["t_final"] >= TGV["t_end"] - 1e-9
    assert v["umax_rel_error_max"] < TGV["umax_max"], v
    assert v["amplitude_rel_error_max"] < TGV["amp_max"], v
    assert v["decay_rate_rel_error"] < TGV["rate"], v
    # and the wrong viscosity (x1.5) fails the same tolerances
    broken = _tgv_errors(str(tmp_path / "broken"), 1.5)
    print("TGV dx=1/20, viscosity x1.5:", broken)
    assert not _tgv_passes(broken)


# ---------------------------------------------------------------- Poiseuille start-up (Morris et al. 1997)
#: dx = L/16 to t = 0.12 s: measured max errors 0.5-0.7 % of u_max at t = 0.0225, 0.045, 0.1125
POIS = {"n": 16, "t_end": 0.12, "tol": 0.02}


def _pois_errors(outdir, viscosity_factor=1.0):
    from jsph.scenes.poiseuille import L

    scene = jsph.make_scene("poiseuille", dx=L / POIS["n"], t_end=POIS["t_end"])
    if viscosity_factor != 1.0:
        scene = scene.with_params(viscosity=scene.params.viscosity * viscosity_factor)
    s = run_quiet(scene, outdir, n_frames=round(POIS["t_end"] / 0.005))
    assert s.stopped is None
    return s.validation


def test_poiseuille_startup_matches_series(tmp_path):
    v = _pois_errors(str(tmp_path))
    print("\nPoiseuille dx=L/16:", v)
    keys = [k for k in v if k.startswith("u_max_error_over_umax_t")]
    assert len(keys) == 3, v
    for k in keys:
        assert v[k] < POIS["tol"], (k, v[k])
    broken = _pois_errors(str(tmp_path / "broken"), 1.5)
    print("Poiseuille dx=L/16, viscosity x1.5:", broken)
    assert max(broken[k] for k in keys) > POIS["tol"], broken


def test_poiseuille_series_matches_reference_csv():
    from jsph.reference import read
    from jsph.scenes.poiseuille import REFERENCE, U_MAX, series

    ref = read(REFERENCE)
    fin = np.isfinite(ref["t_s"])
    err = max(
        float(
            np.max(
                np.abs(
                    series(ref["y_m"][fin & (ref["t_s"] == t)], t) - ref["u_m_per_s"][fin & (ref["t_s"] == t)]
                )
            )
        )
        for t in np.unique(ref["t_s"][fin])
    )
    assert err / U_MAX < 1e-6


# ---------------------------------------------------------------- hydrostatic tank
#: dx = H/15, t = 0.5 s: measured interior RMS 0.41 % (last frame), max 0.53 % over all fluid
#: particles, RMS 0.40 % time-averaged over t >= 0.25 s, max speed 4.5e-4 sqrt(gH)
HYD = {"dx": 1 / 15, "t_end": 0.5, "rms": 0.015, "max_err": 0.02, "speed": 0.003, "rms_avg": 0.01}


def test_hydrostatic_pressure_profile(tmp_path):
    scene = jsph.make_scene("hydrostatic", dx=HYD["dx"], t_end=HYD["t_end"])
    s = run_quiet(scene, str(tmp_path), n_frames=10)
    assert s.stopped is None
    v = s.validation
    print("\nhydrostatic dx=H/15:", {k: x for k, x in v.items() if k != "profile"})
    assert v["pressure_rms_error_rel"] < HYD["rms"], v
    assert v["max_speed_over_sqrt_gH"] < HYD["speed"], v
    # every fluid particle, including the rows next to the bottom wall (Adami extrapolation); the
    # last frame carries an acoustic oscillation (period ~ 4 H / c0 = 0.09 s), so also check the
    # pressure averaged over the second half of the run
    import h5py

    nf = scene.scheme.n_fluid
    g, rho0, H = 9.81, 1000.0, 1.0
    fr = read_frame(s.h5_path, -1)
    y, p = fr["position"][:nf, 1], fr["pressure"][:nf]
    err = (p - rho0 * g * (H - y)) / (rho0 * g * H)
    with h5py.File(s.h5_path, "r") as f:
        late = f["time"][:] >= 0.5 * HYD["t_end"]
        p_avg = f["particles/pressure"][late, :nf].mean(axis=0)
        y_avg = f["particles/position"][late, :nf, 1].mean(axis=0)
    err_avg = (p_avg - rho0 * g * (H - y_avg)) / (rho0 * g * H)
    print(
        "hydrostatic dx=H/15: max |p err| over all fluid particles",
        np.abs(err).max(),
        "time-averaged: max",
        np.abs(err_avg).max(),
        "rms",
        np.sqrt(np.mean(err_avg**2)),
    )
    assert np.abs(err).max() < HYD["max_err"], np.abs(err).max()
    assert np.sqrt(np.mean(err_avg**2)) < HYD["rms_avg"]
    # against the reference CSV profile (binned means)
    from jsph.reference import read

    ref = read("05_analytic/hydrostatic_tank_profile.csv")
    for yc, p_sim, _ in v["profile"]:
        assert abs(p_sim - np.interp(yc, ref["y_over_H"], ref["p_over_rho_g_H"])) < 0.03, (yc, p_sim)


# ---------------------------------------------------------------- 2D dam break vs Martin & Moyce (1952)
#: dx = a/10, T <= 3: measured signed mean +7.1 % (primary) / +8.4 % (alt), max 9.5 % / 12.8 %
DB = {"n": 10, "lead_min": -0.02, "lead_max": 0.20, "max_err": 0.20}


def test_dam_break_surge_front(tmp_path):
    scene = jsph.make_scene("dam_break", dx=0.05715 / DB["n"])
    s = run_quiet(scene, str(tmp_path), n_frames=32)
    assert s.stopped is None
    v = s.validation
    print("\ndam break dx=a/10:", v)
    assert v["n_points"] >= 4 and v["n_points_alt"] >= 10
    for sfx in ("", "_alt"):
        # SPH leads the experiment (typically ~10 %), it must not lag it, and never by far
        assert DB["lead_min"] < v[f"front_mean_signed_rel_error{sfx}"] < DB["lead_max"], v
        assert v[f"front_max_rel_error{sfx}"] < DB["max_err"], v
    d = read_diagnostics(s.h5_path)
    assert np.all(np.diff(d["front_Z_over_a"]) >= -0.05), "the front does not move back"
    assert d["T"][-1] >= 3.0
    # the column collapses: residual height at T = 3 well below the initial 2a
    assert d["column_height_over_a"][0] == pytest.approx(2.0, abs=0.1)
    assert d["column_height_over_a"][-1] < 1.5


# ---------------------------------------------------------------- 3D dam break (slow)
@pytest.mark.slow
def test_dam_break_3d_water_heights(tmp_path):
    """Coarse default dx = 0.06 m to t = 0.8 s: arrival and level of the water at H1-H4 (MARIN)."""
    from jsph.reference import read
    from jsph.scenes.dam_break_3d import REFERENCE

    scene = jsph.make_scene("dam_break_3d", t_end=0.8)
    s = run_quiet(scene, str(tmp_path), n_frames=40)
    assert s.stopped is None
    v = s.validation
    print("\n3D dam break dx=0.06:", v)
    d = read_diagnostics(s.h5_path)
    ref = read(REFERENCE)
    for name in ("H1", "H2", "H3", "H4"):
        assert v[f"{name}_mean_abs_error_m"] < 0.08, v
    # H4 (inside the reservoir) drains: level at 0.8 s within 0.08 m of the experiment
    k = int(np.argmin(np.abs(ref["t_s"] - d["time"][-1])))
    h4_exp = ref[next(c for c in ref if c.startswith("H4_"))][k]
    assert abs(d["H4"][-1] - h4_exp) < 0.08
    # the water reaches H3 and H2 (the first two downstream gauges) within 0.15 s of the experiment
    for name in ("H3", "H2"):
        col = next(c for c in ref if c.startswith(name + "_"))
        t_exp = ref["t_s"][np.argmax(ref[col] > 0.02)]
        t_sim = d["time"][np.argmax(d[name] > 0.02)]
        assert abs(t_sim - t_exp) < 0.15, (name, t_sim, t_exp)
    assert math.isfinite(d["H1"][-1])
