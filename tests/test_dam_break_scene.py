"""The general dam break's obstacle and wet bed (issue 12): one-line option errors, the geometry, the
Stoker (1957) wet-bed solution, a coarse wet-bed run against it with a negative control, and a dry-bed
run into an obstacle (no penetration, positive face pressure after impact, mass conserved)."""

from __future__ import annotations

import math

import h5py
import numpy as np
import pytest
from conftest import run_quiet

import jsph
from jsph.checks import ValidationError
from jsph.io.hdf5 import read_diagnostics, read_probes
from jsph.scenes._dam_break_extras import bore_speed_error
from jsph.scenes._stoker import reflection_catches_bore, stoker, stoker_depth

A, G, RHO0 = 0.05715, 9.81, 1000.0
WET = {"a": 0.6, "height": 0.5, "wet_bed": 0.125}  # 2H x H column, H = 0.3 m, bed d = 0.25 H


# ---------------------------------------------------------------- options
@pytest.mark.parametrize("given, start", [
    ({"obstacle": "1,2,3"}, "obstacle: '1,2,3' is out of range; valid: '' or 'x0,y0,x1,y1'"),
    ({"obstacle": "3,0,2,0.5"}, "obstacle: '3,0,2,0.5' is out of range"),
    ({"obstacle": "0.5,0,1.5,0.5"}, ("obstacle: '0.5,0,1.5,0.5' overlaps the water column [0, 1] x [0, 2]; "
                                     "valid: x0 >= 1 or y0 >= 2")),
    ({"obstacle": "4,0,6,0.5"}, "obstacle: '4,0,6,0.5' is not inside the tank; valid: 0 <= x0 < x1 <= 5"),
    ({"obstacle": "3,0,3.05,0.5"}, ("obstacle: '3,0,3.05,0.5' is 1 particles across at dx = 0.04 a; "
                                    "valid: every edge >= 2 dx = 0.08 a")),
    ({"wet_bed": -0.1}, "wet_bed: -0.1 is out of range; valid: 0 <= wet_bed < 10 (and < height)"),
    ({"wet_bed": 2.5}, "wet_bed: 2.5 is 62.5 rows of particles at dx = 0.04 a; valid: 2 dx = 0.08 <= wet_bed"),
    ({"wet_bed": 0.05}, "wet_bed: 0.05 is 1.25 rows"),
    ({"graded": 3.0, "obstacle": "3,0,3.4,0.5"}, "graded: 3.0 is out of range with obstacle set; valid: graded = 1"),
    ({"graded": 3.0, "wet_bed": 0.5}, "graded: 3.0 is out of range with wet_bed set"),
])
def test_bad_obstacle_and_wet_bed_are_one_line_errors(given, start):
    with pytest.raises(ValidationError) as e:
        jsph.make_scene("dam_break", **given)
    msg = str(e.value)
    assert msg.startswith(start), msg
    assert "\n" not in msg


# ---------------------------------------------------------------- geometry
def _split(scene):
    x = np.asarray(scene.particles.position, np.float64)
    nf = scene.scheme.n_fluid
    return x, nf


def test_obstacle_is_a_wall_lattice_and_the_bed_has_a_hole_there():
    """dx = a/10: obstacle [3a, 3.4a] x [0, 0.5a] = 4 x 5 wall particles at dx (its own block, after the
    tank), the tank and column as without it; with a bed d = 0.3a (3 rows) the bed is (L - a)/dx columns
    minus the 4 the obstacle stands in, and every fluid cell is outside the obstacle box."""
    dx = A / 10
    plain = jsph.make_scene("dam_break", dx=dx)
    sc = jsph.make_scene("dam_break", dx=dx, obstacle="3,0,3.4,0.5")
    x, nf = _split(sc)
    assert nf == plain.scheme.n_fluid == 10 * 20
    assert sc.particles.n - plain.particles.n == 4 * 5
    obst = x[plain.particles.n:]
    assert obst[:, 0].min() == pytest.approx(3 * A + dx / 2) and obst[:, 1].max() == pytest.approx(0.5 * A - dx / 2)
    np.testing.assert_array_equal(np.asarray(sc.particles.position)[:plain.particles.n],
                                  np.asarray(plain.particles.position))
    wet = jsph.make_scene("dam_break", dx=dx, obstacle="3,0,3.4,0.5", wet_bed=0.3)
    x, nf = _split(wet)
    assert nf == 10 * 20 + (40 - 4) * 3
    lo, hi = np.array([3 * A, 0.0]), np.array([3.4 * A, 0.5 * A])
    gap = np.max(np.maximum(lo - x[:nf], x[:nf] - hi), axis=1)
    assert gap.min() == pytest.approx(dx / 2)  # the fluid beside the obstacle, one dx from its particles


def test_wet_bed_depth_and_hydrostatic_density():
    """The bed: whole rows (d = 0.3a = 3 dx) from x = a to the tank end, top row at d - dx/2, density
    in Tait balance with rho0 g (d - y) under its own surface (float64: to round-off); the column
    rows are those of the dry scene; at t = 0 the bore diagnostic sits at the gate (within one bin of 4 dx)."""
    dx = A / 10
    dry = jsph.make_scene("dam_break", dx=dx, dtype="float64")
    sc = jsph.make_scene("dam_break", dx=dx, wet_bed=0.3, dtype="float64")
    x, nf = _split(sc)
    n_col = dry.scheme.n_fluid
    np.testing.assert_array_equal(np.asarray(sc.particles.position)[:n_col],
                                  np.asarray(dry.particles.position)[:n_col])
    bed = x[n_col:nf]
    assert len(bed) == 40 * 3
    assert bed[:, 0].min() == pytest.approx(A + dx / 2) and bed[:, 0].max() == pytest.approx(5 * A - dx / 2)
    assert bed[:, 1].max() == pytest.approx(0.3 * A - dx / 2)
    c0 = 10.0 * math.sqrt(2 * G * 2 * A)
    rho = np.asarray(sc.particles.density)[n_col:nf]
    p = RHO0 * c0**2 / 7.0 * ((rho / RHO0) ** 7 - 1.0)
    np.testing.assert_allclose(p, RHO0 * G * (0.3 * A - bed[:, 1]), rtol=1e-9)
    fr = {"position": x, "mass": np.asarray(sc.particles.mass), "density": np.asarray(sc.particles.density),
          "time": 0.0}
    diag = sc.diagnostics(fr)
    assert "front_Z_over_a" not in diag and abs(diag["bore_x_over_a"] - 1.0) <= 4 * dx / A


def test_depth_profile_of_the_still_bed_is_its_depth():
    """t = 0, dx = a/20, tank 110 dx (27.5 bins of 4 dx: the last one 2 dx wide): every bin holds whole
    columns of particles, so the depth is H = 10 dx over the column and d = 5 dx over the bed to
    round-off, and the bore sits between the last column bin's centre and the first bed bin's, at
    a - 2 dx + 4 dx (H - level) / (H - d). (Bins of L / round(L / 4 dx) = 3.93-4.1 dx, the first
    version, hold 3, 4 or 5 columns: a 25 % ripple that read a bed bin as the bore.)"""
    from jsph.scenes._dam_break_extras import bore_front, bore_level, depth_profile

    a, H, d, dx = 0.6, 0.3, 0.15, 0.03
    sc = jsph.make_scene("dam_break", dx=dx, tank_length=5.5, **{**WET, "wet_bed": 0.25})
    x, nf = _split(sc)
    vol = np.asarray(sc.particles.mass, np.float64)[:nf] / np.asarray(sc.particles.density, np.float64)[:nf]
    c, depth = depth_profile(x[:nf], vol, L=5.5 * a, dx=dx)
    assert len(c) == 28 and c[-1] == pytest.approx(5.5 * a - dx)
    np.testing.assert_allclose(depth[c < a], H, rtol=1e-6)
    np.testing.assert_allclose(depth[c > a], d, rtol=1e-6)
    level = bore_level(d, H)
    want = a - 2 * dx + 4 * dx * (H - level) / (H - d)
    assert bore_front(x[:nf], vol, L=5.5 * a, dx=dx, level=level) == pytest.approx(want, rel=1e-6)


# ---------------------------------------------------------------- Stoker
def _conservation_solve(r):
    """(U, h_m, u_m) from mass and momentum across the bore and the rarefaction's Riemann invariant,
    solved together by scipy's fsolve (a formulation independent of ``stoker``'s conjugate depth)."""
    from scipy.optimize import fsolve

    def f(v):
        U, h, u = v
        return [U * (h - r) - h * u, U * h * u - (h * u * u + 0.5 * h * h - 0.5 * r * r), u + 2 * math.sqrt(h) - 2]

    return fsolve(f, [1.0, 0.5 * (1 + r), 0.5], xtol=1e-12)


@pytest.mark.parametrize("r", [0.01, 0.1, 0.25, 0.5, 0.9])
def test_stoker_equals_an_independent_conservation_solve(r):
    np.testing.assert_allclose(stoker(r), _conservation_solve(r), rtol=1e-9)  # fsolve's xtol 1e-12


def test_stoker_limits_and_mass_of_the_profile():
    """d -> H: a sound wave, U -> sqrt(gH); d -> 0: Ritter's dry front 2 sqrt(gH), approached slowly
    (U = 1.90 at d/H = 1e-6) and never exceeded; the profile h(x, t) conserves the water (the
    Riemann solution's mass balance, which ties h_m, U and the fan together) to the quadrature error."""
    assert stoker(1 - 1e-6).bore_speed == pytest.approx(1.0, abs=1e-5)
    speeds = [stoker(r).bore_speed for r in (1e-3, 1e-6, 1e-9, 1e-12)]
    assert np.all(np.diff(speeds) > 0) and speeds[-1] < 2.0 and speeds[1] > 1.89
    with pytest.raises(ValueError, match="depth_ratio: 0 is out of range"):
        stoker(0)
    for r in (0.1, 0.25, 0.6):
        x = np.linspace(-3.0, 3.0, 600_001)
        h = stoker_depth(x, 1.0, r)
        excess = np.trapezoid(h - np.where(x < 0, 1.0, r), x)
        assert abs(excess) < 1e-5, (r, excess)
        s = stoker(r)
        tail = s.velocity - math.sqrt(s.depth)
        assert (2 - tail) ** 2 / 9 == pytest.approx(s.depth, rel=1e-12)  # the fan ends at h_m


def test_reflection_time_against_integrating_the_characteristic():
    """The reflected rarefaction head (dx/dt = u + c through the fan and the middle state, from the
    back wall x = -l at t = l) meets the bore at the closed-form time (scipy's solve_ivp, rtol 1e-10)."""
    from scipy.integrate import solve_ivp

    r, ell = 0.25, 2.0
    s = stoker(r)
    tail = s.velocity - math.sqrt(s.depth)

    def rhs(t, x):
        xi = x[0] / t
        return [4.0 / 3.0 + xi / 3.0 if xi < tail else s.velocity + math.sqrt(s.depth)]

    hit = lambda t, x: x[0] - s.bore_speed * t
    hit.terminal = True
    sol = solve_ivp(rhs, (ell, 100.0), [-ell], events=hit, rtol=1e-10, atol=1e-12, max_step=0.01)
    assert reflection_catches_bore(r, ell) == pytest.approx(sol.t_events[0][0], rel=1e-6)


# ---------------------------------------------------------------- runs
def test_coarse_wet_bed_against_stoker_with_an_obstacle_and_a_wrong_gravity(tmp_path):
    """The validation's configuration (docs/validation.md: 2H x H column, H = 0.3 m, d = 0.25 H) at its
    coarsest H/dx = 12 (d = 3 rows), in a tank of 11 H with an obstacle [9.5H, 10H] x [0, 0.75H] at the
    far end (the bore reaches it after the fit window), to t = 9.5 sqrt(H/g), frames every 0.1:
    * bore speed over 4 <= t sqrt(g/H) <= 7.44 (after the collapse, until the bore is 2H from the far
      wall) within 10 % of Stoker's U = 0.9406 sqrt(gH) (measured -3.3 % with the Riemann default, +0.3 %
      with the standard scheme). The speed over this short window scatters with the bore's breaking: +0.3 /
      +0.3 / +7.6 % at H/dx = 12 / 16 / 24 in the validation's runs of the standard scheme (frames every 0.25),
      -4.9 / -4.3 / -0.2 % over the longer window to 10.1 there (Riemann: -5.4 / -2.8 / -0.6 %);
    * the obstacle's upstream face stands in still water until the bore comes: the probe at y = d/2
      (mid-depth: the fluid rows in its support are symmetric, so the linear hydrostatic field is
      exact at t = 0) reads rho g (d/2) within 5 % of rho g d per sample for t sqrt(g/H) <= 5
      (measured 1.2 %: the acoustic noise of the release, cf. the hydrostatic tank's 2.5 %,
      tests/test_probes.py), the mean within 1.5 % (measured 1.0 %, standard scheme 0.89 %); after impact
      (t >= 8.5) the face is loaded above hydrostatic by > 0.2 rho g d (measured 1.9, standard 1.8);
    * no fluid more than dx/2 inside the obstacle in any frame, the mass the same in every frame.
    Negative control: the same scene with gravity x 0.6 (U ~ sqrt(g): 23 % slower) fails the speed bound
    (measured -22.5 %) and the hydrostatic one (19 %: its initial density is in balance with 9.81)."""
    a, H, d, t_scale = 0.6, 0.3, 0.075, math.sqrt(0.3 / G)
    scene = jsph.make_scene("dam_break", dx=a / 24, tank_length=5.5, t_end=9.5 * t_scale, obstacle="4.75,0,5,0.375",
                            probes=f"{4.75 * a},{d / 2}", probe_dt=0.05 * t_scale, **WET)
    out = {}
    for gain in (1.0, 0.6):
        sc = scene if gain == 1.0 else scene.with_params(gravity=[0.0, -G * gain])
        t_end = None if gain == 1.0 else 7.5 * t_scale  # the control needs the fit window only
        s = run_quiet(sc, str(tmp_path / f"g{gain}"), n_frames=95 if gain == 1.0 else 75, t_end=t_end)
        assert s.stopped is None
        dg, pr = read_diagnostics(s.h5_path), read_probes(s.h5_path)
        err = bore_speed_error(dg["time"], dg["bore_x_over_a"] * a, a=a, H=H, d=d, L=5.5 * a, g=G)
        assert err["n_frames"] >= 33 and err["t_to"] == pytest.approx(7.44, abs=0.01)
        t_p = pr["time"] / t_scale
        e = (pr["pressure"][:, 0] - RHO0 * G * d / 2) / (RHO0 * G * d)
        load = e[t_p >= 8.5].mean() if gain == 1.0 else float("nan")  # the control stops at t = 7.5
        out[gain] = (err["bore_speed_rel_error"], np.abs(e[t_p <= 5]).max(), abs(e[t_p <= 5].mean()), load)
        assert np.all(dg["obstacle_penetrated"] == 0)
        np.testing.assert_array_equal(dg["total_mass"], dg["total_mass"][0])
    print("wet bed (speed error, max / mean hydrostatic error, load after impact):", out)
    speed, p_max, p_mean, load = out[1.0]
    assert abs(speed) < 0.10 and p_max < 0.05 and p_mean < 0.015 and load > 0.2
    speed, p_max, p_mean, _ = out[0.6]
    assert abs(speed) > 0.10 and p_mean > 0.015


def test_dry_dam_break_into_an_obstacle(tmp_path):
    """dx = a/10 to T = 2.9, obstacle [3a, 3.4a] x [0, 0.6a] (the CLI case of docs/validation.md at a
    coarse dx): no fluid particle more than dx/2 inside it in any frame, the total mass is the same in
    every frame, all fluid stays in the tank, and the probe on its upstream face at y = 0.15a reads
    nothing before the surge arrives (T < 1.5) and a positive pressure after impact (mean over
    T >= 2.5 above 0.2 rho g a: the surge running up the face, measured 1.3 rho g a)."""
    dx = A / 10
    sc = jsph.make_scene("dam_break", dx=dx, obstacle="3,0,3.4,0.6", probes=f"{3 * A},{0.15 * A}",
                         probe_dt=0.005)
    s = run_quiet(sc, str(tmp_path), n_frames=16, t_end=2.9 / math.sqrt(2 * G / A))
    assert s.stopped is None
    dg = read_diagnostics(s.h5_path)
    assert np.all(dg["obstacle_penetrated"] == 0)
    np.testing.assert_array_equal(dg["total_mass"], dg["total_mass"][0])
    with h5py.File(s.h5_path, "r") as f:
        xf = f["particles/position"][-1][: sc.scheme.n_fluid]
    assert xf[:, 0].min() > 0 and xf[:, 0].max() < 5 * A and xf[:, 1].min() > 0
    pr = read_probes(s.h5_path)
    T = pr["time"] * math.sqrt(2 * G / A)
    p = pr["pressure"][:, 0] / (RHO0 * G * A)
    print("obstacle face: p / rho g a before", np.abs(p[T < 1.5]).max(), "after", p[T >= 2.5].mean())
    assert np.abs(p[T < 1.5]).max() < 1e-6
    assert p[T >= 2.5].mean() > 0.2
