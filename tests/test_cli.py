"""Command line: every bad input gives ONE line naming the parameter, exit status 2, no traceback.

Most cases call ``jsph.cli.main`` in-process (fast); a few go through the installed ``jsph``
entry point in a subprocess to check the real exit status and stderr.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys

import h5py
import numpy as np
import pytest

import jsph
from jsph.cli import main
from jsph.scenes import SCENES

# (argv after "run", words the one-line message must contain)
BAD_RUNS = [
    (["taylor_green", "--dx", "0"], ["--dx", "> 0"]),
    (["taylor_green", "--dx", "-0.01"], ["--dx", "> 0"]),
    (["taylor_green", "--dx", "nan"], ["--dx", "> 0"]),
    (["taylor_green", "--set", "dx=-1"], ["dx", "dx > 0"]),
    (["dam_break", "--dx", "0.05"], ["dx", "too coarse", "dx <="]),
    (["taylor_green", "--dx", "0.5"], ["dx", "too coarse"]),
    (["dam_break_3d", "--dx", "0.2"], ["dx", "too coarse"]),
    (["taylor_green", "--t-end", "0"], ["--t-end", "> 0"]),
    (["taylor_green", "--t-end", "-1"], ["--t-end", "> 0"]),
    (["taylor_green", "--set", "t_end=nan"], ["t_end", "t_end > 0"]),
    (["no_such_scene"], ["scene", "no_such_scene", "dam_break"]),
    (["taylor_green", "--set", "foo=1"], ["foo", "unknown option", "valid:", "re"]),
    (["taylor_green", "--set", "re=abc"], ["re", "expected float", "abc"]),
    (["taylor_green", "--set", "shifting=maybe"], ["shifting", "expected bool"]),
    (["taylor_green", "--set", "re=0.5"], ["re", "out of range", "valid"]),
    (["dam_break", "--set", "alpha=-1"], ["alpha", "out of range", "0..2"]),
    (["taylor_green", "--set", "re"], ["--set", "KEY=VALUE"]),
    (["taylor_green", "--set", "kernel=gauss"], ["kernel", "cubic"]),
    (["taylor_green", "--dtype", "float16"], ["--dtype", "float32", "float64"]),
    (["taylor_green", "--set", "dtype=int32"], ["dtype", "float32 | float64"]),
    (["taylor_green", "--nnps", "bogus"], ["nnps", "bogus", "improved_linked_list"]),
    (["taylor_green", "--frames", "0"], ["--frames", ">= 1"]),
    (["dam_break", "--set", "a=nan"], ["a", "out of range"]),
]


def _one_line_error(err: str, words):
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1, f"expected one line, got:\n{err}"
    assert "Traceback" not in err
    assert lines[0].startswith("jsph: error:"), lines[0]
    for w in words:
        assert w in lines[0], f"{w!r} not in {lines[0]!r}"


@pytest.mark.parametrize("argv,words", BAD_RUNS, ids=[" ".join(a) for a, _ in BAD_RUNS])
def test_bad_input_one_line_exit_2(argv, words, tmp_path, capsys):
    rc = main(["run", *argv, "--out", str(tmp_path / "o"), "--no-progress"])
    captured = capsys.readouterr()
    assert rc == 2
    _one_line_error(captured.err, words)
    assert not (tmp_path / "o" / f"{argv[0]}.h5").exists()


def test_output_dir_is_a_file(tmp_path, capsys):
    f = tmp_path / "afile"
    f.write_text("x")
    rc = main(["run", "taylor_green", "--out", str(f), "--no-progress"])
    assert rc == 2
    _one_line_error(capsys.readouterr().err, ["--out", "not a directory"])


def test_output_dir_cannot_be_created(tmp_path, capsys):
    f = tmp_path / "afile"
    f.write_text("x")
    rc = main(["run", "taylor_green", "--out", str(f / "sub"), "--no-progress"])
    assert rc == 2
    _one_line_error(capsys.readouterr().err, ["--out", "cannot create"])


@pytest.mark.skipif(hasattr(os, "geteuid") and os.geteuid() == 0, reason="root can write to read-only dirs")
def test_output_dir_read_only(tmp_path, capsys):
    d = tmp_path / "ro"
    d.mkdir()
    d.chmod(0o500)
    try:
        rc = main(["run", "taylor_green", "--out", str(d), "--no-progress"])
    finally:
        d.chmod(0o700)
    assert rc == 2
    _one_line_error(capsys.readouterr().err, ["--out", "not writable"])


def test_argparse_errors_exit_2(capsys):
    with pytest.raises(SystemExit) as e:
        main(["run", "taylor_green", "--dx", "abc"])
    assert e.value.code == 2
    assert "--dx" in capsys.readouterr().err
    with pytest.raises(SystemExit) as e:
        main(["frobnicate"])
    assert e.value.code == 2


def test_scenes_lists_every_scene(capsys):
    assert main(["scenes"]) == 0
    lines = [ln for ln in capsys.readouterr().out.splitlines() if ln.strip()]
    assert [ln.split()[0] for ln in lines] == list(SCENES)
    assert all(len(ln.split()) > 3 for ln in lines), "each scene has a one-line description"
    assert set(SCENES) >= {"dam_break", "dam_break_3d", "taylor_green", "poiseuille", "hydrostatic"}


@pytest.mark.parametrize("scene", SCENES)
def test_options_lists_scene_options(scene, capsys):
    assert main(["options", scene]) == 0
    lines = [ln for ln in capsys.readouterr().out.splitlines() if ln.strip()]
    assert lines[-1].startswith("stages and terms at the default options: ")  # the scheme in words
    names = [ln.split()[0] for ln in lines[:-1]]
    assert {"dx", "t_end", "dtype", "kernel"} <= set(names)
    assert set(names) == set(jsph.scenes.scene_options(scene))


def test_options_unknown_scene(capsys):
    assert main(["options", "nope"]) == 2
    _one_line_error(capsys.readouterr().err, ["scene", "nope"])


# ---------------------------------------------------------------- Python API mirrors the CLI
@pytest.mark.parametrize(
    "opts,words",
    [
        ({"dx": 0.5}, ["dx", "too coarse"]),
        ({"foo": 1}, ["unknown option", "foo"]),
        ({"re": "abc"}, ["re", "expected float"]),
        ({"re": True}, ["re", "expected float"]),
        ({"dtype": "float16"}, ["dtype"]),
        ({"kernel": 3}, ["kernel", "expected str"]),
    ],
)
def test_make_scene_raises_value_error(opts, words):
    with pytest.raises(ValueError) as e:
        jsph.make_scene("taylor_green", **opts)
    for w in words:
        assert w in str(e.value)


def test_make_scene_unknown():
    with pytest.raises(ValueError, match="unknown scene"):
        jsph.make_scene("nope")


@pytest.mark.parametrize("field", ["position", "velocity", "density", "mass"])
def test_nan_in_initial_state_raises(field, tmp_path):
    import dataclasses

    import equinox as eqx
    import jax.numpy as jnp

    scene = jsph.make_scene("taylor_green", dx=1 / 12)
    p = scene.particles
    a = np.array(getattr(p, field))
    a.reshape(-1)[5] = np.nan
    new = jnp.asarray(a, getattr(p, field).dtype)
    bad = dataclasses.replace(scene, particles=eqx.tree_at(lambda s: getattr(s, field), p, new))
    with pytest.raises(ValueError, match=rf"initial state: {field}"):
        jsph.simulate(bad, out=str(tmp_path), progress=False, png=False)
    assert not (tmp_path / "taylor_green.h5").exists(), "nothing is written for a rejected state"


@pytest.mark.parametrize("t_end", [0.0, -1.0, float("nan"), float("inf")])
def test_simulate_rejects_bad_t_end(t_end, tmp_path):
    scene = jsph.make_scene("taylor_green", dx=1 / 12)
    with pytest.raises(ValueError, match="t_end"):
        jsph.simulate(scene, out=str(tmp_path), t_end=t_end, progress=False, png=False)


# ---------------------------------------------------------------- the installed entry point
def _jsph_cmd():
    exe = shutil.which("jsph")
    return [exe] if exe else [sys.executable, "-m", "jsph.cli"]


@pytest.mark.parametrize(
    "argv,words",
    [
        (["run", "dam_break", "--dx", "0.05"], ["dx", "too coarse"]),
        (["run", "taylor_green", "--set", "re=abc"], ["re", "expected float"]),
        (["run", "nope"], ["scene", "nope"]),
    ],
)
def test_entry_point_bad_input(argv, words, tmp_path):
    r = subprocess.run(
        _jsph_cmd() + argv + ["--out", str(tmp_path)],
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )
    assert r.returncode == 2
    _one_line_error(r.stderr, words)


def test_entry_point_runs_and_prints_summary(tmp_path):
    """The main job's path end to end at a tiny size: h5 + png + summary lines, exit 0."""
    out = tmp_path / "res"
    r = subprocess.run(
        _jsph_cmd()
        + [
            "run",
            "taylor_green",
            "--dx",
            str(1 / 12),
            "--t-end",
            "0.01",
            "--out",
            str(out),
            "--frames",
            "2",
            "--no-progress",
            "--dtype",
            "float64",
        ],
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
    )
    assert r.returncode == 0, r.stderr
    text = r.stdout
    for w in ("particles", "steps", "wall time", "particle-steps/s", "validation", "umax_rel_error"):
        assert w in text, (w, text)
    assert (out / "taylor_green.h5").exists() and (out / "taylor_green.png").stat().st_size > 1000
    assert (out / "taylor_green.xdmf").exists() and (out / "taylor_green.case.toml").exists()
    with h5py.File(out / "taylor_green.h5", "r") as f:
        assert f["particles/position"].dtype == np.float64
        assert len(f["time"]) == 3


# ---------------------------------------------------------------- scenes listing, missing reference data
def test_scenes_command_imports_no_scene_and_no_new_jax_module():
    """`jsph scenes` reads the names and descriptions from the scene sources: it imports no scene
    module and nothing of JAX beyond what `import jsph` itself imports."""
    code = """
import sys
import jsph.cli
before = set(sys.modules)
assert jsph.cli.main(["scenes"]) == 0
new = set(sys.modules) - before
bad = sorted(m for m in new if m.startswith(("jax", "jsph.scenes", "equinox")))
print("NEW", bad)
"""
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip().splitlines()[-1] == "NEW []"
    names = [ln.split()[0] for ln in r.stdout.splitlines()[:-1]]
    assert names == list(SCENES)


@pytest.mark.parametrize("scene, dx", [("dam_break", "1e-6"), ("dam_break_3d", "1e-4"), ("hydrostatic", "1e-5"),
                                       ("poiseuille", "2e-8"), ("taylor_green", "1e-5")])
def test_hopeless_size_is_refused_before_jax_loads(scene, dx):
    """Issue 15: ``jsph run SCENE --dx <tiny>`` is refused with the memory estimate before JAX (1-3 s of
    imports) loads: the built-in scenes resolve their options and run the size check first
    (``scenes/_options.preflight``). Asserted by the modules loaded, not by a wall time."""
    code = f"""
import sys
import jsph.cli
rc = jsph.cli.main(["run", "{scene}", "--dx", "{dx}", "--no-progress"])
print("RC", rc, sorted(m for m in sys.modules if m.split(".")[0] in ("jax", "jaxlib", "equinox")))
"""
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert r.stdout.strip().splitlines()[-1] == "RC 2 []", (r.stdout, r.stderr)
    err = r.stderr.strip().splitlines()
    assert len(err) == 1 and err[0].startswith(f"jsph: error: memory: {scene} at dx = ") and "available" in err[0], err


def test_scene_option_names_match_the_solver():
    """The light option layer's list of neighbour searches is the solver's (no drift)."""
    from jsph.neighbors import METHODS
    from jsph.scenes._options import NNPS_METHODS

    assert sorted(NNPS_METHODS) == sorted(METHODS)


def test_scene_table_matches_modules():
    from jsph.cli import scene_table
    from jsph.scenes import scene_module

    assert scene_table() == [(n, scene_module(n).DESCRIPTION) for n in SCENES]


def test_run_without_reference_data_exits_0(tmp_path, monkeypatch, capsys):
    """A pip-installed user has no ../shared/reference: the run completes and says validation was skipped."""
    import jsph.reference

    def missing():
        raise FileNotFoundError("reference data not found: set JSPH_REFERENCE to the shared/reference folder")

    monkeypatch.setattr(jsph.reference, "reference_dir", missing)
    rc = main(["run", "dam_break", "--dx", str(0.05715 / 6), "--t-end", "0.005", "--frames", "1",
               "--out", str(tmp_path), "--no-progress"])
    out = capsys.readouterr()
    assert rc == 0, out.err
    assert "validation skipped: reference data not found" in out.out
    assert "results:" in out.out and (tmp_path / "dam_break.h5").exists() and (tmp_path / "dam_break.png").exists()
    assert (tmp_path / "dam_break.xdmf").exists()


def test_dx_adjustment_is_printed(tmp_path, capsys):
    rc = main(["run", "dam_break", "--dx", "0.009", "--t-end", "0.002", "--frames", "1", "--out", str(tmp_path),
               "--no-progress"])
    assert rc == 0
    assert "note: dx 0.009 was adjusted to 0.009525" in capsys.readouterr().out  # a / 6 = 0.05715 / 6
