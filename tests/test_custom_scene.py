"""Scenes users write: the public SceneBuilder, the registry (register, files, entry points), the
shipped example, the reached-ratio warning of graded models, and the built-in scenes rebuilt on the
builder bit for bit against the construction they replaced."""

from __future__ import annotations

import hashlib
import json
import math
import os
import re
import sys
import types
import warnings

import numpy as np
import pytest

import jsph
from jsph.scenes import (BUILTIN_SCENES, GradedReachWarning, Material, Option, SceneBuilder,
                         make_scene, register_scene, scene_module, scene_names, scene_options, unregister_scene)

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
EXAMPLE = os.path.join(ROOT, "docs", "examples", "custom_scene.py")
FLUID, WALL = jsph.FLUID, jsph.WALL


def _kinds(scene):
    k = np.asarray(scene.particles.kind)
    return int((k == FLUID).sum()), int((k == WALL).sum()), k


def _box_scene(**given):
    """A 2D closed tank [0, 1]^2 with a column and an obstacle standing in a fluid layer."""
    b = SceneBuilder("box_test", {}, given, dim=2, default_dx=0.05, gravity=(0.0, -9.81))
    b.material(rho0=1000.0, c0=20.0)
    b.tank((0.0, 0.0), (1.0, 1.0), open_top=False)
    b.obstacle((0.5, 0.0), (0.7, 0.3))
    b.fluid((0.0, 0.0), (1.0, 0.2), density="hydrostatic")
    return b


# ---------------------------------------------------------------- builder
def test_builder_counts_order_and_no_fluid_in_obstacle():
    """Uniform model: the layer minus the obstacle columns (exact lattice count), walls = a closed
    3-layer shell (lattice count of the padded box minus the inner box) plus the obstacle lattice."""
    b = _box_scene()
    sc = b.build(t_end=0.1)
    nf, nw, kind = _kinds(sc)
    dx, L = 0.05, 3  # cubic spline, h/dx = 1.23: ceil(2 * 1.23) = 3 layers
    assert b.layers == L
    n_layer = round(1.0 / dx) * round(0.2 / dx)
    n_hole = round(0.2 / dx) * round(0.2 / dx)  # obstacle x in [0.5, 0.7] over the layer's 4 rows
    assert nf == n_layer - n_hole
    n_shell = (round(1.0 / dx) + 2 * L) ** 2 - round(1.0 / dx) ** 2
    n_obstacle = round(0.2 / 0.05) * round(0.3 / 0.05)
    assert nw == n_shell + n_obstacle
    # [fluid | tank | obstacle] rows, and the builder's blocks say so
    assert np.all(kind[:nf] == FLUID) and np.all(kind[nf:] == WALL)
    assert b.rows("fluid") == slice(0, nf) and b.rows("tank") == slice(nf, nf + n_shell)
    assert b.rows("obstacle0") == slice(nf + n_shell, nf + nw)
    x = np.asarray(sc.particles.position, np.float64)
    xf = x[:nf]
    inside = (xf[:, 0] > 0.5) & (xf[:, 0] < 0.7) & (xf[:, 1] < 0.3)
    assert not inside.any()
    # masses: the hydrostatic initial density times the own area; walls rho0 dx^2
    rho = 1000.0 * (1 + 7 * 9.81 * (0.2 - xf[:, 1]) / 20.0**2) ** (1 / 7)
    np.testing.assert_allclose(np.asarray(sc.particles.density)[:nf], rho, rtol=1e-6)  # float32 storage
    np.testing.assert_allclose(np.asarray(sc.particles.mass)[nf:], 1000.0 * dx**2, rtol=1e-6)
    assert sc.options["graded_reached"] == 1.0 and set(sc.option_spec) == set(jsph.scenes.COMMON_OPTIONS)


def test_builder_obstacle_added_after_fluid_also_removes_it():
    b = SceneBuilder("t", {}, {}, dim=2, default_dx=0.05, gravity=(0.0, -9.81))
    b.material(rho0=1000.0, c0=20.0)
    b.fluid((0.0, 0.0), (1.0, 0.2))
    n0 = b.n_fluid
    b.obstacle((0.5, 0.0), (0.7, 0.3))
    assert b.n_fluid == n0 - 16


def test_builder_misaligned_obstacle_leaves_no_overlap():
    """An obstacle off the fluid lattice: every fluid cell that overlaps it is removed, none further."""
    b = SceneBuilder("t", {}, {}, dim=2, default_dx=0.05)
    b.material()
    b.fluid((0.0, 0.0), (1.0, 1.0))
    b.obstacle((0.33, 0.41), (0.52, 0.58), spacing=0.02)
    x = np.concatenate([f.position for f in b.fluids])
    gap = np.max(np.maximum(np.maximum([0.33, 0.41] - x, x - [0.52, 0.58]), 0), axis=1)
    assert gap.min() >= 0.025 - 1e-12  # cell half-width: no fluid cell overlaps the obstacle
    n_all = 20 * 20
    # removed cells: centres within 0.025 of the box on both axes: x centres 0.325..0.525, y 0.425..0.575
    assert n_all - b.n_fluid == 5 * 4


def test_builder_graded_fine_near_obstacle():
    """Fluid graded around an obstacle (roi = obstacle_roi): spacing dx at the obstacle's faces,
    growing with the distance from it (law of geometry.graded_spacing), up to the ratio far away;
    the fluid has an exact hole where the obstacle stands."""
    dx, R = 0.01, 3.0
    b = SceneBuilder("t", {}, {"graded": R, "growth": 1.15}, dim=2, default_dx=dx, gravity=(0.0, -9.81))
    b.material(c0=20.0)
    b.tank((0.0, 0.0), (2.0, 0.5), open_top=True)
    b.obstacle((0.9, 0.0), (1.1, 0.2))
    b.fluid((0.0, 0.0), (2.0, 0.4), roi=b.obstacle_roi())
    sc = b.build(t_end=0.1)
    nf, _, _ = _kinds(sc)
    x, s = np.asarray(sc.particles.position, np.float64)[:nf], np.asarray(sc.particles.spacing, np.float64)[:nf]
    d = np.max(np.maximum(np.maximum([0.9, 0.0] - x, x - [1.1, 0.2]), 0), axis=1)
    near = d < 0.8 * dx  # the first layer around the obstacle (centres at dx/2)
    np.testing.assert_allclose(s[near], dx, rtol=0.05)  # per-side fitting: a few per cent
    assert s[d > 0.5].min() > 2.0 * dx and s.max() == pytest.approx(R * dx, rel=0.06)
    # spacing follows the layer law of the distance from the obstacle (geometry.graded_spacing: the
    # continuous law through the layer centres; the per-side fitting stretches layers by <= ~5 %)
    from jsph.geometry import graded_spacing

    law = graded_spacing(x, b.obstacle_roi(), dx_min=dx, ratio=R, growth=1.15)
    assert np.max(np.abs(s / law - 1)) < 0.06
    # exact tiling of the layer minus the obstacle: sum spacing^2 = area
    assert np.sum(b.fluids[0].spacing ** 2) == pytest.approx(2.0 * 0.4 - 0.2 * 0.2, rel=1e-9)  # float64 host set
    assert sc.options["graded_reached"] == pytest.approx(s.max() / dx, rel=1e-3)


def test_builder_materials_and_velocity():
    b = SceneBuilder("t", {}, {}, dim=2, default_dx=0.1)
    water = b.material(Material(rho0=1000.0, c0=30.0))
    oil = b.material(rho0=800.0, c0=25.0, nu=1e-4)
    b.fluid((0, 0), (1, 0.5), material=water, velocity=(1.0, 0.0))
    b.fluid((0, 0.5), (1, 1), material=oil, velocity=lambda x: np.stack([x[:, 1], 0 * x[:, 1]], 1))
    b.domain((0, 0), (1, 1), periodic=(True, True))
    sc = b.build(t_end=1.0, u_ref=1.0)
    mat = np.asarray(sc.particles.material)
    assert np.all(mat[:50] == 0) and np.all(mat[50:] == 1)
    np.testing.assert_allclose(np.asarray(sc.params.rho0), [1000.0, 800.0])
    np.testing.assert_allclose(np.asarray(sc.params.viscosity), [0.0, 800.0 * 1e-4], rtol=1e-6)
    np.testing.assert_allclose(np.asarray(sc.particles.mass)[50:], 800.0 * 0.01, rtol=1e-6)
    np.testing.assert_allclose(np.asarray(sc.particles.velocity)[:50, 0], 1.0)
    np.testing.assert_allclose(np.asarray(sc.particles.velocity)[50:, 0], np.asarray(sc.particles.position)[50:, 1])
    # dt: CFL at the largest c0 and the viscous limit of the largest nu (Morris 1997)
    h = 1.23 * 0.1
    assert sc.dt == pytest.approx(min(0.25 * h / (30.0 + 1.0), 0.125 * h**2 / 1e-4))


@pytest.mark.parametrize("call, match", [
    (lambda b: b.fluid((0, 0), (1,)), "fluid: lo and hi must have 2 components"),
    (lambda b: b.fluid((0, 0), (-1, 1)), "fluid: need finite lo < hi"),
    (lambda b: b.fluid((0, 0), (1, 1), material=3), "material: 3 is not a material index"),
    (lambda b: b.fluid((0, 0), (1, 1), mass="x"), "mass: must be 'initial' or 'reference'"),
    (lambda b: b.fluid((0, 0), (1, 1), density="hydrostatik"), "density: must be None, 'hydrostatic'"),
    (lambda b: b.fluid((0, 0), (1, 1), velocity=(1, 2, 3)), r"velocity: expected \[2\]"),
    (lambda b: b.obstacle((0, 0), (0.2, 0.2), spacing=0.5), "spacing: 0.5 is out of range"),
    (lambda b: b.material(rho0=-1.0), "material rho0: -1.0 is out of range"),
    (lambda b: b.material(c0=float("nan")), "material c0: nan is out of range"),
    (lambda b: (b.tank((0, 0), (1, 1)), b.tank((0, 0), (1, 1))), "tank: a scene has one tank"),
    (lambda b: (b.tank((0, 0), (1, 1)), b.fluid((0, 0), (2, 0.5)), b.build(t_end=1)), "fluid: box .* is not inside"),
    (lambda b: b.build(t_end=1.0), "fluid: scene 't' has no fluid particles"),
    (lambda b: b.rows("obstacle3"), "block: 'obstacle3' is not a block"),
    (lambda b: b.fluid((0, 0), (1, 1), pressure=lambda x: -1e9 + 0 * x[:, 0]), "pressure: below -rho0 c0"),
    (lambda b: (b.fluid((0, 0), (1, 1)), b.domain((0, 0), (0.5, 1)), b.build(t_end=1)), "domain: 50 particle"),
])
def test_builder_bad_input_one_line(call, match):
    b = SceneBuilder("t", {}, {}, dim=2, default_dx=0.1)
    b.material()
    with pytest.raises(ValueError, match=match) as e:
        call(b)
    assert "\n" not in str(e.value)


def test_builder_bad_options_and_dx():
    with pytest.raises(ValueError, match="unknown option"):
        SceneBuilder("t", {}, {"bogus": 1}, dim=2, default_dx=0.1)
    with pytest.raises(ValueError, match="dim: must be 2 or 3"):
        SceneBuilder("t", {}, {}, dim=4)
    b = SceneBuilder("t", {}, {}, dim=2)
    b.material()
    with pytest.raises(ValueError, match="dx: scene 't' sets no default spacing"):
        b.fluid((0, 0), (1, 1))
    with pytest.raises(ValueError, match="material: scene 't' defines none"):
        SceneBuilder("t", {}, {}, dim=2, default_dx=0.1).stable_dt()
    with pytest.raises(ValueError, match="gravity: expected 2 finite components"):
        SceneBuilder("t", {}, {}, dim=2, gravity=(0, 0, -9.81))


def test_terms_are_passed_to_assemble(monkeypatch):
    """``build(terms=...)`` reaches assemble unchanged (the scheme construction owns what they mean)."""
    from jsph.scenes import _builder

    seen = {}
    real = _builder.assemble

    def spy(**kw):
        seen["terms"] = kw["terms"]
        kw["terms"] = None
        return real(**kw)

    monkeypatch.setattr(_builder, "assemble", spy)
    sentinel = ("a", "b")
    b = _box_scene()
    b.build(t_end=0.1, terms=sentinel)
    assert seen["terms"] is sentinel


# ---------------------------------------------------------------- graded: requested vs reached
def test_graded_reach_warning_names_ratio_and_remedies():
    """hydrostatic --graded 4: the 1 m tank is 15 dx from its walls, growth 1.1 needs ~36 dx to reach
    4 dx; the warning gives the reached ratio, why and what to change, and the options record it."""
    with pytest.warns(GradedReachWarning) as rec:
        sc = make_scene("hydrostatic", graded=4.0, quiet_start=False)
    msg = str(rec[0].message)
    assert "\n" not in msg
    reached = sc.options["graded_reached"]
    s = np.asarray(sc.particles.spacing)[: _kinds(sc)[0]]
    assert reached == pytest.approx(s.max() / sc.options["dx"], rel=1e-3) and reached < 3.0
    assert f"reaches only {reached:.3g}" in msg and "requested stretching ratio 4" in msg
    assert "enlarge the region" in msg and "set growth =" in msg and "region of interest" in msg
    # the growth it names does reach the ratio (within the fitting tolerance): the advice is right
    g = float(re.search(r"set growth = ([0-9.]+)", msg).group(1))
    with warnings.catch_warnings():
        warnings.simplefilter("error", GradedReachWarning)
        sc2 = make_scene("hydrostatic", graded=4.0, growth=g, quiet_start=False)
    assert sc2.options["graded_reached"] >= 0.95 * 4.0


def test_graded_reach_no_warning_when_reached():
    with warnings.catch_warnings():
        warnings.simplefilter("error", GradedReachWarning)
        sc = make_scene("hydrostatic", graded=2.0, growth=1.2, quiet_start=False)
    assert sc.options["graded_reached"] >= 1.9


def test_graded_reach_geometry():
    """distance_to_reach: the band layer plus dx growth^k up to the ratio (closed form)."""
    from jsph.geometry import distance_to_reach, growth_to_reach

    dx, g, R = 0.1, 1.2, 2.0
    k = math.ceil(math.log(R) / math.log(g))  # 4 growing layers: 1.2, 1.44, 1.728, 2 (capped)
    expect = dx * (1 + sum(min(R, g**j) for j in range(1, k + 1)))
    assert distance_to_reach(R, g, dx) == pytest.approx(expect)
    g_need = growth_to_reach(R, expect, dx)
    assert g_need <= g + 1e-9 and distance_to_reach(R, g_need, dx) <= expect
    assert growth_to_reach(R, 0.5 * dx, dx) is None


# ---------------------------------------------------------------- registry
def test_register_scene_factory_and_module():
    def tiny(**options):
        b = SceneBuilder("tiny", {"depth": Option(0.3, float, "water depth")}, options, dim=2, default_dx=0.05,
                         gravity=(0, -9.81))
        b.material(c0=20.0)
        b.tank((0, 0), (0.5, 0.5))
        b.fluid((0, 0), (0.5, b.options["depth"]), density="hydrostatic")
        return b.build(t_end=0.1)

    tiny.OPTIONS = {"depth": Option(0.3, float, "water depth")}
    register_scene("tiny_test", tiny)
    try:
        assert "tiny_test" in scene_names() and "tiny_test" in jsph.scenes.SCENES
        assert make_scene("tiny_test", depth=0.2).n_particles > 0
        assert "depth" in scene_options("tiny_test") and "dx" in scene_options("tiny_test")
        with pytest.raises(ValueError, match="already exists"):
            register_scene("tiny_test", tiny)
        with pytest.raises(ValueError, match="already exists"):
            register_scene("dam_break", tiny)
        mod = types.ModuleType("fake_mod")
        mod.scene, mod.DESCRIPTION = tiny, "a module scene"
        register_scene("tiny_test", mod, replace=True)
        assert scene_module("tiny_test").DESCRIPTION == "a module scene"
    finally:
        unregister_scene("tiny_test")
    assert "tiny_test" not in scene_names()
    with pytest.raises(ValueError, match="unknown scene 'tiny_test'"):
        make_scene("tiny_test")


def test_scene_from_file_options_without_declaration(tmp_path):
    """A file without OPTIONS: scene_options reads what its builder recorded; --set-style strings parse."""
    f = tmp_path / "pool.py"
    f.write_text(
        "from jsph.scenes import Option, SceneBuilder\n"
        "def scene(**options):\n"
        "    b = SceneBuilder('pool', {'depth': Option(0.3, float, 'depth')}, options, dim=2, default_dx=0.05,\n"
        "                     gravity=(0, -9.81))\n"
        "    b.material(c0=20.0)\n"
        "    b.tank((0, 0), (0.5, 0.5))\n"
        "    b.fluid((0, 0), (0.5, b.options['depth']), density='hydrostatic')\n"
        "    return b.build(t_end=0.1)\n")
    assert "depth" in scene_options(str(f))
    sc = make_scene(str(f), depth="0.2", dx="0.05")
    assert sc.name == "pool" and _kinds(sc)[0] == 10 * 4
    bad = tmp_path / "bad.py"
    bad.write_text("x = 1\n")
    with pytest.raises(ValueError, match="defines no function scene"):
        make_scene(str(bad))
    with pytest.raises(ValueError, match="not found"):
        make_scene(str(tmp_path / "missing.py"))
    worse = tmp_path / "worse.py"
    worse.write_text("def scene(**options):\n    return 42\n")
    with pytest.raises(ValueError, match="returned int, expected a jsph.scenes.Scene"):
        make_scene(str(worse))


def test_entry_point_scenes(monkeypatch, tmp_path):
    """Scenes that another distribution declares in the entry-point group ``jsph.scenes``."""
    import importlib.metadata as md

    pkg = tmp_path / "plugin_pkg_jsph"
    pkg.mkdir()
    (pkg / "__init__.py").write_text(
        '"""A plug-in scene: a small pool."""\n'
        "from jsph.scenes import SceneBuilder\n"
        "DESCRIPTION = 'plug-in pool'\n"
        "OPTIONS = {}\n"
        "def scene(**options):\n"
        "    b = SceneBuilder('plugin_pool', OPTIONS, options, dim=2, default_dx=0.1)\n"
        "    b.material(c0=20.0)\n"
        "    b.tank((0, 0), (0.5, 0.5))\n"
        "    b.fluid((0, 0), (0.5, 0.3))\n"
        "    return b.build(t_end=0.1)\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    eps = md.EntryPoints([md.EntryPoint("plugin_pool", "plugin_pkg_jsph", "jsph.scenes"),
                          md.EntryPoint("broken_pool", "no_such_module_jsph", "jsph.scenes")])
    real = md.entry_points

    def fake(**kw):
        return eps.select(**kw) if kw.get("group") == "jsph.scenes" else real(**kw)

    monkeypatch.setattr(md, "entry_points", fake)
    assert scene_names()[: len(BUILTIN_SCENES)] == BUILTIN_SCENES
    assert {"plugin_pool", "broken_pool"} <= set(scene_names())
    assert scene_module("plugin_pool").DESCRIPTION == "plug-in pool"
    assert make_scene("plugin_pool").name == "plugin_pool"
    with pytest.raises(ValueError, match="entry point 'no_such_module_jsph' failed to load"):
        make_scene("broken_pool")


# ---------------------------------------------------------------- the shipped example
def test_example_uses_public_names_only():
    src = open(EXAMPLE).read()
    for path in [EXAMPLE, os.path.join(ROOT, "docs", "examples", "plot_initial.py")]:
        src = open(path).read()
        assert not re.search(r"from\s+jsph[\w.]*\._", src), path
        assert not re.search(r"jsph(\.\w+)*\._\w", src), path
    assert "def scene(**options)" in open(EXAMPLE).read()


def test_example_builds_graded_around_the_obstacle():
    sc = make_scene(EXAMPLE, dx=0.03)
    nf, nw, kind = _kinds(sc)
    x, s = np.asarray(sc.particles.position, np.float64), np.asarray(sc.particles.spacing, np.float64)
    dx = sc.options["dx"]
    # the obstacle's own particles are at dx on its faces; the tank walls are fine next to the obstacle
    # and coarser far from it (on the lid)
    xw, sw = x[nf:], s[nf:]
    o = sc.options
    x0, w, ho = o["obstacle_x"], o["obstacle_width"], o["obstacle_height"]
    floor_near = (xw[:, 1] < 0) & (np.abs(xw[:, 0] - (x0 + w / 2)) < w / 2)
    lid = xw[:, 1] > o["tank_height"]
    assert sw[floor_near].max() < 1.1 * dx and sw[lid].min() > 1.5 * dx
    # fluid only in the column, none in the obstacle; uniform model has more particles
    assert np.all(x[:nf, 0] < o["column_width"])
    uniform = make_scene(EXAMPLE, dx=0.03, graded=1.0)
    assert uniform.n_particles > sc.n_particles
    bed = make_scene(EXAMPLE, dx=0.03, bed_depth=0.06)
    xb = np.asarray(bed.particles.position, np.float64)[: _kinds(bed)[0]]
    assert not np.any((xb[:, 0] > x0) & (xb[:, 0] < x0 + w) & (xb[:, 1] < ho))
    assert _kinds(bed)[0] > nf


# ---------------------------------------------------------------- built-ins: the rewrite changed nothing
BASELINE = json.load(open(os.path.join(HERE, "test_custom_scene_baseline.json")))["cases"]


def _sha(a):
    return hashlib.sha256(np.ascontiguousarray(a).tobytes()).hexdigest()


@pytest.mark.parametrize("case", sorted(BASELINE))
def test_builtin_scene_bit_for_bit(case):
    """Particles (every field), parameters, dt, t_end and options of the built-in scenes equal, bit for bit,
    those of the construction before the rewrite on SceneBuilder (sha256 of the arrays, git 67cf4a4); a float64
    array that differs in its last bits (NumPy's SIMD paths differ by CPU) must match in its float32 rounding."""
    ref = BASELINE[case]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", GradedReachWarning)
        sc = make_scene(ref["scene"], **ref["options"])
    for key, (shape, dtype, digest, *rounded) in ref["arrays"].items():
        group, field = key.split(".")
        a = np.asarray(getattr(getattr(sc, group), field))
        assert list(a.shape) == shape and str(a.dtype) == dtype, key
        if rounded and _sha(a) != digest:  # float64 through NumPy's cos/pow: last-ulp differences between
            a = a.astype(np.float32)      # its AVX-512 and AVX2 paths; the float32 rounding must still agree
            digest = rounded[0]
        assert _sha(a) == digest, f"{case}: {key} differs"
    assert sc.dt == ref["dt"] and sc.t_end == ref["t_end"] and sc.n_steps == ref["n_steps"]
    opts = json.loads(json.dumps(sc.options, default=str))
    assert {k: opts.get(k) for k in ref["resolved_options"]} == ref["resolved_options"]


# ---------------------------------------------------------------- analytic targets the scenes carry
def _fake_out(final, info=None):
    return types.SimpleNamespace(final=final, info=info)


def test_analytic_losses_match_their_formulas():
    """Each scene's analytic_loss against the same loss written independently in NumPy."""
    import jax.numpy as jnp

    from jsph.scenes import poiseuille as P

    tg = make_scene("taylor_green", dx=1 / 12)
    p0 = tg.particles
    nf = _kinds(tg)[0]
    t = jnp.asarray([0.01, 0.02], jnp.float32)
    m, v = np.asarray(p0.mass, np.float64), np.asarray(p0.velocity, np.float64)
    e0 = 0.5 * np.sum(m * np.sum(v**2, 1))
    ke = jnp.asarray(e0 * np.array([0.97, 0.95]), jnp.float32)
    got = float(tg.analytic_loss(_fake_out(None, types.SimpleNamespace(time=t, kinetic_energy=ke)), p0))
    exact = e0 * np.exp(-16 * np.pi**2 * np.asarray(t, np.float64) / 100.0)
    assert got == pytest.approx(np.mean((np.asarray(ke, np.float64) / exact - 1) ** 2), rel=1e-4)
    assert "kinetic-energy decay" in tg.analytic_loss.description and nf == p0.n

    hs = make_scene("hydrostatic", dx=0.1, quiet_start=False)
    nf = _kinds(hs)[0]
    y = np.asarray(hs.particles.position, np.float64)[:nf, 1]
    pr = 1000 * 9.81 * (1.0 - y) * (1 + 0.01 * np.sin(7 * y))
    fr = types.SimpleNamespace(position=hs.particles.position, pressure=jnp.asarray(
        np.concatenate([pr, np.zeros(hs.particles.n - nf)]), jnp.float32))
    err = (pr - 1000 * 9.81 * (1.0 - y)) / (1000 * 9.81)
    interior = (y > 0.3) & (y < 0.7)
    got = float(hs.analytic_loss(_fake_out(fr), hs.particles))
    assert got == pytest.approx(np.mean(err[interior] ** 2), rel=1e-4)

    po = make_scene("poiseuille", dx=1e-4)
    nf = _kinds(po)[0]
    y = np.asarray(po.particles.position, np.float64)[:nf, 1]
    t_f = 0.05
    u = P.series(y, t_f) * 1.01
    vel = np.zeros((po.particles.n, 2))
    vel[:nf, 0] = u
    fr = types.SimpleNamespace(position=po.particles.position, velocity=jnp.asarray(vel, jnp.float32),
                               time=jnp.asarray(t_f, jnp.float32))
    got = float(po.analytic_loss(_fake_out(fr), po.particles))
    assert got == pytest.approx(np.mean(((u - P.series(y, t_f)) / P.U_MAX) ** 2), rel=1e-3)
    for name in ("dam_break", "dam_break_3d"):
        assert make_scene(name, dx={"dam_break": 0.05715 / 8, "dam_break_3d": 0.1}[name]).analytic_loss is None


def test_scenes_listing_keeps_builtins_first():
    assert tuple(jsph.scenes.SCENES)[: len(BUILTIN_SCENES)] == BUILTIN_SCENES
    assert sys.modules["jsph.scenes"].scene_module("taylor_green").exact_velocity is not None


# ---------------------------------------------------------------- the CLI takes a scene file
def test_cli_options_and_run_of_a_scene_file(tmp_path, capsys):
    """``jsph options FILE.py`` lists the file's options; ``jsph run FILE.py`` runs its scene() with
    options from the command line (in-process main(), a handful of steps)."""
    from jsph.cli import main

    assert main(["options", EXAMPLE]) == 0
    out = capsys.readouterr().out
    assert "obstacle_x" in out and "graded" in out
    dt = make_scene(EXAMPLE, dx=0.03).dt
    rc = main(["run", EXAMPLE, "--dx", "0.03", "--t-end", repr(3 * dt), "--frames", "1", "--no-progress",
               "--out", str(tmp_path)])
    assert rc == 0 and (tmp_path / "custom_scene.h5").exists()
    assert main(["run", str(tmp_path / "nope.py"), "--out", str(tmp_path)]) == 2
    assert "not found" in capsys.readouterr().err
