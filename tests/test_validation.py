"""Validation at small resolution against ``../shared/reference`` (analytic solutions, experiments).

Each tolerance has a criterion that does not come from the code's own output:
* Taylor-Green: about half the effect of the smallest viscosity error the test must detect (x 1.2, measured
  at dx = 1/20 with the symmetric pressure form of sessions 8-15: decay rate +18.5 % -> 0.09; mode amplitude at
  t = 0.5 -7.2 % -> 0.036; the max speed, noisier (one particle), 0.12; with the difference form of session 16
  x 1.2 gives 16.7 % / 6.5 %, so the same bounds still sit near half of it); negative control: viscosity x 1.2
  fails.
* lid-driven cavity: at dx = 1/25, t = 8 the centre-line RMS errors against Ghia's Re = 100 table are
  2.3 % / 2.7 % of U (measured; 3.5 % allowed: the coarse run's boundary layer under the lid); the
  same profiles against Ghia's Re = 400 table must fail (the check tells the Reynolds number apart).
* Poiseuille: 2 % of u_max, below the 5-10 % effect of viscosity x 1.5 on the start-up profile
  at the three reference times; negative control: viscosity x 1.5 fails. Steady state (t = 1 s): the issue's
  target, 1 % of u_max (measured at L/16: 0.73 % with the default Laplacian-corrected operator); negative
  control: the plain Morris operator (measured 2.0 %: its lattice viscosity is 1.35 % low) fails it.
* hydrostatic: starts from the wrong (uniform-density) state; tolerances = half a 2 % weight error;
  negative control: g x 1.02 fails (see HYD).
* dam break: the literature band -- SPH and the experiment agree to within ~10-20 % on the front
  (the gate-opening delay of Martin & Moyce makes SPH lead, Colagrossi & Landrini 2003): lead in
  (-2 %, +20 %), max error 20 %.
Measured figures: docs/validation.md.
Higher resolutions, tables and plots: ``experiments/validate_*.py``.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from conftest import needs_reference, run_quiet

import jsph
from jsph.io.hdf5 import read_diagnostics

pytestmark = needs_reference

# ---------------------------------------------------------------- Taylor-Green (Re = 100)
#: dx = 1/20, t = 0.5, the scene default (difference-form pressure, corrected viscosity, consistent shifting, no
#: background pressure, delta 0.1): measured u_max error 4.2 % (noisy: one particle's speed), mode amplitude 0.8 %
#: at most, fitted decay rate 2.3 % (too slow: this coarse run's error, which converges at order 1.6, docs);
#: viscosity x1.2: amplitude 6.5 %, rate 16.7 % (the symmetric form of sessions 8-15: 0.9 % / 0.03 % at x1.0,
#: 7.2 % / 18.5 % at x1.2; the former scheme, p_b = rho U^2 and the plain shift: 4.2 % / 9.6 % at x1.0)
TGV = {"dx": 1 / 20, "t_end": 0.5, "umax_max": 0.12, "amp_max": 0.036, "rate": 0.09}


def _tgv_errors(outdir, viscosity_factor=1.0, dx=TGV["dx"]):
    scene = jsph.make_scene("taylor_green", dx=dx, t_end=TGV["t_end"])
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
    # and the wrong viscosity (x1.2) fails the same tolerances
    broken = _tgv_errors(str(tmp_path / "broken"), 1.2)
    print("TGV dx=1/20, viscosity x1.2:", broken)
    assert not _tgv_passes(broken)


def test_taylor_green_converges(tmp_path):
    """The default scheme's decay error falls with dx (issue: errors halve or better per halving of dx).
    Measured at t = 0.5: decay rate 2.3 % (1/20) -> 0.58 % (1/40), mode amplitude (t = 0.5) 0.79 % -> 0.24 %, i.e.
    order ~1.7-2 (to t = 1: 1.96 / 0.59 / 0.20 % at 1/25, 1/50, 1/100, docs/validation.md). Bound: at least
    halving (order >= 1), the issue's criterion; the symmetric form of sessions 8-15 failed it (its error grew
    from 0.25 % at 1/50 to 1.0 % at 1/100)."""
    coarse = _tgv_errors(str(tmp_path / "c"), dx=1 / 20)
    fine = _tgv_errors(str(tmp_path / "f"), dx=1 / 40)
    print(f"\nTGV t=0.5 decay-rate error {coarse['decay_rate_rel_error']:.4f} -> {fine['decay_rate_rel_error']:.4f}, "
          f"A error {coarse['amplitude_rel_error_final']:.4f} -> {fine['amplitude_rel_error_final']:.4f}")
    assert fine["decay_rate_rel_error"] < 0.5 * coarse["decay_rate_rel_error"], (coarse, fine)
    assert fine["amplitude_rel_error_final"] < 0.5 * coarse["amplitude_rel_error_final"], (coarse, fine)


# ---------------------------------------------------------------- lid-driven cavity (Ghia et al. 1982)
#: dx = 1/25, t = 8: measured RMS errors u 2.25 %, v 2.66 % of U (max 6.0 % / 3.9 %); dx = 1/50, t = 20:
#: 0.9 % / 1.4 % (docs/validation.md)
CAVITY = {"n": 25, "t_end": 8.0, "rms": 0.035}


def test_cavity_centrelines_match_ghia(tmp_path):
    """The profiles averaged over the last quarter (frames every 0.5 s: t = 6..8, ``steady_centreline_errors``):
    u RMS 2.8-3.3 %, v 1.0-1.6 % of U in four runs that differ only by round-off (one- and two-tier neighbour
    lists; 16 frames, as here, and 32); single frames of such runs ranged over 2.2-4.5 % (u), so the last frame
    alone cannot carry a tolerance. Allowed 3.5 %; the same profiles are ~10 % off Ghia's Re = 400 column."""
    from jsph.scenes.cavity import steady_centreline_errors

    scene = jsph.make_scene("cavity", dx=1 / CAVITY["n"], t_end=CAVITY["t_end"])
    s = run_quiet(scene, str(tmp_path), n_frames=16)
    assert s.stopped is None
    v = s.validation
    print("\ncavity Re = 100, dx = 1/25:", v)
    assert v["t_final"] >= CAVITY["t_end"] - 1e-6
    assert v["u_centreline_rms_error"] < CAVITY["rms"], v
    assert v["v_centreline_rms_error"] < CAVITY["rms"], v
    # the same flow against the Re = 400 table: the measure separates Reynolds numbers
    assert v["n_frames_averaged"] == 5
    wrong = steady_centreline_errors(s.h5_path, scene.scheme.n_fluid, 400.0, scene.scheme.kernel)
    print("the same run against Ghia's Re = 400:", wrong)
    assert max(wrong["u_centreline_rms_error"], wrong["v_centreline_rms_error"]) > CAVITY["rms"], wrong


# ---------------------------------------------------------------- Poiseuille start-up (Morris et al. 1997)
#: dx = L/16 to t = 0.12 s: measured max errors 0.50 / 0.54 / 0.62 % of u_max at t = 0.0225, 0.045, 0.1125 (corrected
#: viscous operator, the default since session 10)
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


def _pois_steady_error(outdir, corrected):
    from jsph.scenes.poiseuille import L

    scene = jsph.make_scene("poiseuille", dx=L / POIS["n"], t_end=1.0, viscous_correction=corrected)
    s = run_quiet(scene, outdir, n_frames=4)
    assert s.stopped is None
    return s.validation["u_max_error_over_umax_t1"]


def test_poiseuille_steady_state_within_one_percent(tmp_path):
    """Steady state at L/16 (t = 1 s, ~1,400 steps): within the 1 % target with the corrected viscous operator
    (measured 0.73 %); the plain Morris operator (measured 2.0 %) must fail the same target."""
    corrected = _pois_steady_error(str(tmp_path / "corrected"), True)
    plain = _pois_steady_error(str(tmp_path / "plain"), False)
    print(f"\nPoiseuille L/16 steady: corrected {corrected:.3%}, plain {plain:.3%}")
    assert corrected < 0.01
    assert plain > 0.01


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
#: dx = H/15 to t = 1 s. The run starts at the WRONG state (uniform density rho0: p = 0 everywhere, an
#: rms error of ~58 % of rho0 g H), so the solver has to build the hydrostatic pressure itself
#: (walls carry the weight). The acoustic oscillation this starts (period ~ 4 H / c0 = 0.09 s) is
#: averaged over t >= 0.5 s. Tolerance: half the pressure change of a 2 % error in g (the smallest
#: weight error this test must detect): 0.02 (1 - y/H) has rms 0.02/sqrt(3) = 1.15 % -> 0.6 %, max 2 %
#: -> 1 % (of rho0 g H); the negative control runs g x 1.02 and must FAIL it. Measured: rms 0.14 %,
#: max 0.32 %; g x 1.02: rms 1.05 %, max 1.95 %. Binned profile vs the CSV: the same 1 %.
HYD = {"dx": 1 / 15, "t_end": 1.0, "rms_avg": 0.006, "max_avg": 0.01, "profile": 0.01}


def _hydrostatic_average(outdir, gravity_factor=1.0):
    """Time-averaged (t >= t_end / 2) fluid pressure error (p - rho0 g (H - y)) / (rho0 g H), from rest
    at uniform density; returns (error [n_fluid], y [n_fluid], summary)."""
    import dataclasses

    import equinox as eqx
    import h5py
    import jax.numpy as jnp

    scene = jsph.make_scene("hydrostatic", dx=HYD["dx"], t_end=HYD["t_end"], quiet_start=False)  # replaced below
    nf = scene.scheme.n_fluid
    p = scene.particles
    rho = np.asarray(p.density).copy()
    rho[:nf] = 1000.0  # uniform density: zero pressure, the hydrostatic state is NOT the start
    scene = dataclasses.replace(scene, particles=eqx.tree_at(lambda q: q.density, p, jnp.asarray(rho, p.density.dtype)))
    if gravity_factor != 1.0:
        scene = scene.with_params(gravity=np.asarray(scene.params.gravity) * gravity_factor)
    s = run_quiet(scene, outdir, n_frames=20)
    assert s.stopped is None
    g, rho0, H = 9.81, 1000.0, 1.0
    with h5py.File(s.h5_path, "r") as f:
        late = f["time"][:] >= 0.5 * HYD["t_end"]
        p_avg = f["particles/pressure"][late, :nf].mean(axis=0)
        y_avg = f["particles/position"][late, :nf, 1].mean(axis=0)
        p_first = f["particles/pressure"][0, :nf]
    err = (p_avg - rho0 * g * (H - y_avg)) / (rho0 * g * H)
    err0 = (p_first - rho0 * g * (H - y_avg)) / (rho0 * g * H)
    return err, y_avg, {"rms": float(np.sqrt(np.mean(err**2))), "max": float(np.abs(err).max()),
                        "rms_start": float(np.sqrt(np.mean(err0**2))), "summary": s}


def _hyd_passes(r):
    return r["rms"] < HYD["rms_avg"] and r["max"] < HYD["max_avg"]


def test_hydrostatic_pressure_profile(tmp_path):
    err, y, r = _hydrostatic_average(str(tmp_path))
    print("\nhydrostatic dx=H/15 from uniform density:", {k: v for k, v in r.items() if k != "summary"})
    assert r["rms_start"] > 0.3  # the start is far from the answer (the test is not "stays exact")
    assert _hyd_passes(r), r
    # binned time-averaged profile against the reference CSV (Adami et al. 2012 tank, p = rho g (H - y))
    from jsph.reference import read

    ref = read("05_analytic/hydrostatic_tank_profile.csv")
    p_sim = err + (1.0 - y)
    edges = np.linspace(0.0, 1.0, 11)
    p_ref = np.interp(y, ref["y_over_H"], ref["p_over_rho_g_H"])  # the CSV at each particle's height
    for a, b in itertools.pairwise(edges):
        sel = (y >= a) & (y < b)
        assert abs(p_sim[sel].mean() - p_ref[sel].mean()) < HYD["profile"], (a, b)
    # negative control: 2 % more weight must fail the same tolerance
    _, _, broken = _hydrostatic_average(str(tmp_path / "broken"), gravity_factor=1.02)
    print("hydrostatic, g x 1.02:", {k: v for k, v in broken.items() if k != "summary"})
    assert not _hyd_passes(broken), broken


# ---------------------------------------------------------------- 2D dam break vs Martin & Moyce (1952)
#: dx = a/10, T <= 3, the Riemann default: measured signed mean +6.6 % (primary) / +7.6 % (alt), max 9.9 % / 10.9 %
#: (the standard scheme: +7.1 % / +8.4 %, max 9.5 % / 12.8 %)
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
