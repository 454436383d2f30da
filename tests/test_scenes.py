"""Every scene: documented options, a consistent initial state, and a smoke run of a few steps
(PySPH runs each example for one step; here four steps at the coarsest allowed resolution)."""

from __future__ import annotations

import math

import h5py
import jax
import numpy as np
import pytest
from conftest import run_quiet

import jsph
from jsph.scenes import SCENES, scene_module, scene_options

#: coarsest resolution each scene accepts (keeps the smoke runs to seconds)
COARSE = {
    "dam_break": 0.05715 / 8,
    "dam_break_3d": 0.1,
    "taylor_green": 1 / 12,
    "poiseuille": 1e-3 / 10,
    "hydrostatic": 0.1,
}


def test_every_scene_has_a_smoke_resolution():
    assert set(COARSE) == set(SCENES)


@pytest.mark.parametrize("name", SCENES)
def test_scene_module_documents_itself(name):
    mod = scene_module(name)
    assert mod.__doc__ and len(mod.__doc__.splitlines()) > 3
    assert isinstance(mod.DESCRIPTION, str) and mod.DESCRIPTION
    for key, opt in scene_options(name).items():
        assert opt.help, f"{name}.{key} has no help line"
        assert isinstance(opt.default, opt.type), f"{name}.{key}: default {opt.default!r} is not {opt.type}"


@pytest.mark.parametrize("name", SCENES)
def test_scene_initial_state(name):
    scene = jsph.make_scene(name, dx=COARSE[name])
    p = scene.particles
    nf, nw = scene.scheme.n_fluid, scene.scheme.n_wall
    assert p.n == nf + nw and nf > 0
    kind = np.asarray(p.kind)
    assert np.all(kind[:nf] == jsph.FLUID) and np.all(kind[nf:] == jsph.WALL)
    for field in ("position", "velocity", "density", "mass", "h", "spacing"):
        assert np.all(np.isfinite(np.asarray(getattr(p, field)))), field
    assert np.all(np.asarray(p.mass) > 0) and np.all(np.asarray(p.h) > 0)
    assert scene.dt > 0 and scene.t_end > 0 and math.isfinite(scene.dt)
    # configuration: every documented option is recorded, with the resolved dx
    assert set(scene.options) == set(scene_options(name))
    assert scene.options["dx"] > 0
    # particles inside the box
    x = np.asarray(p.position)
    lo, hi = np.array(scene.scheme.box.lo), np.array(scene.scheme.box.hi)
    assert np.all(x >= lo) and np.all(x <= hi)
    # no two particles on top of each other
    from scipy.spatial import cKDTree

    d, _ = cKDTree(x).query(x, k=2)
    assert d[:, 1].min() > 0.25 * float(np.min(np.asarray(p.spacing)))


@pytest.mark.parametrize("name", ["taylor_green", "hydrostatic"])
def test_default_resolution_and_with_params(name):
    scene = jsph.make_scene(name)
    s2 = scene.with_params(alpha=0.3)
    assert float(s2.params.alpha) == pytest.approx(0.3)
    assert float(scene.params.alpha) != pytest.approx(0.3), "with_params returns a copy"
    assert jax.tree_util.tree_structure(s2.params) == jax.tree_util.tree_structure(scene.params)


@pytest.mark.parametrize("name", SCENES)
def test_smoke_run(name, outdir):
    scene = jsph.make_scene(name, dx=COARSE[name])
    s = run_quiet(scene, outdir, t_end=4 * scene.dt, n_frames=1)
    assert s.stopped is None and s.n_steps == 4
    with h5py.File(s.h5_path, "r") as f:
        assert f["time"].shape == (2,)
        for k in ("position", "velocity", "density", "pressure"):
            assert np.all(np.isfinite(f["particles"][k][-1])), k
        diag = {k: f["diagnostics"][k][:] for k in f["diagnostics"]}
    assert len(diag) > 2, "the scene adds its own diagnostics"
    assert isinstance(s.validation, dict)


@pytest.mark.parametrize("kernel", ["wendland", "quintic"])
def test_smoke_other_kernels(kernel, outdir):
    """The non-default kernels run in a walled scene (wall layers follow the kernel support)."""
    scene = jsph.make_scene("hydrostatic", dx=0.1, kernel=kernel)
    s = run_quiet(scene, outdir, t_end=4 * scene.dt, n_frames=1)
    assert s.stopped is None
    with h5py.File(s.h5_path, "r") as f:
        p = f["particles/pressure"][-1][: scene.scheme.n_fluid]
    assert np.all(np.isfinite(p))
