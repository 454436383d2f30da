"""jsph.calibrate: bounded reparametrisation, a twin experiment (recover a known h_ratio), saved
history and plot, the CLI, and clear errors."""

import csv
import json
import os

import numpy as np
import pytest

import jsph
from jsph.calibration import Bounds, field_target, resolve_bounds, target_from_spec
from jsph.cli import main

FAST_COMPILE = {"xla_backend_optimization_level": 0}


@pytest.fixture(scope="module")
def scene():
    return jsph.make_scene("taylor_green", dx=1 / 10, dtype="float64")


def test_bounds_round_trip_and_defaults():
    b = Bounds(0.9, 2.0)
    x = np.array([0.95, 1.23, 1.99])
    np.testing.assert_allclose(np.asarray(b.to_constrained(b.to_unconstrained(x))), x, rtol=1e-12)
    assert 0.9 <= float(b.to_constrained(-50.0)) < 1.0 and 1.9 < float(b.to_constrained(50.0)) <= 2.0
    pos = Bounds(0.0, float("inf"))
    np.testing.assert_allclose(float(pos.to_constrained(pos.to_unconstrained(3.0))), 3.0, rtol=1e-12)
    assert resolve_bounds(["h_ratio"], None)["h_ratio"] == Bounds(0.9, 2.0)
    with pytest.raises(ValueError, match="no default range"):
        resolve_bounds(["gamma"], None)


def test_twin_experiment_recovers_h_ratio_and_saves_history(scene, tmp_path):
    """Target = the final velocities and positions of a run with h_ratio = 1.4; start at 1.23. Then a
    huge learning rate: the iterates stay in [0.9, 2.0]."""
    truth = jsph.make_rollout(scene, 20, capacity_h_ratio=2.0, compiler_options=FAST_COMPILE)(
        scene.with_params(h_ratio=1.4).params)
    assert int(truth.overflow) == 0
    tgt = field_target(truth, scene, fields=("velocity", "position"))
    res = jsph.calibrate(scene, "h_ratio", tgt, n_steps=20, iterations=12, progress=False, out=str(tmp_path),
                         compiler_options=FAST_COMPILE)
    print("\n" + "\n".join(res.lines()))
    assert res.stopped is None
    assert abs(res.values["h_ratio"] - 1.4) < 1e-2, res.values
    hs = [r["params"]["h_ratio"] for r in res.history]
    assert all(0.9 < h < 2.0 for h in hs)
    assert res.history[0]["loss"] > 100 * res.loss
    with open(res.paths["json"]) as f:
        saved = json.load(f)
    assert saved["params"] == ["h_ratio"] and saved["bounds"]["h_ratio"] == [0.9, 2.0]
    assert len(saved["history"]) == len(res.history)
    with open(res.paths["csv"]) as f:
        rows = list(csv.DictReader(f))
    assert {"iteration", "loss", "h_ratio", "grad_h_ratio"} <= set(rows[0])
    assert os.path.getsize(res.paths["png"]) > 1000
    # a huge step cannot leave the range (sigmoid reparametrisation); same compiled loss
    res = jsph.calibrate(scene, "h_ratio", tgt, n_steps=20, iterations=3, learning_rate=20.0, progress=False,
                         init={"h_ratio": 1.9}, compiler_options=FAST_COMPILE)
    assert all(0.9 <= r["params"]["h_ratio"] <= 2.0 for r in res.history)


def test_errors_name_the_parameter(scene):
    with pytest.raises(ValueError, match="not a parameter"):
        jsph.calibrate(scene, "hratio", "analytic")
    with pytest.raises(ValueError, match="without artificial viscosity"):
        jsph.calibrate(scene, "alpha", "analytic")
    with pytest.raises(ValueError, match="outside its range"):
        jsph.calibrate(scene, "h_ratio", "analytic", init={"h_ratio": 2.5})
    with pytest.raises(ValueError, match="no analytic solution"):
        target_from_spec("analytic", jsph.make_scene("dam_break", dx=0.05715 / 8))
    with pytest.raises(FileNotFoundError):
        target_from_spec("no/such/file.csv", scene)
    t = target_from_spec("05_analytic/taylor_green_2d_Re100_decay.csv", scene)
    assert t.quantity == "kinetic_energy_ratio" and t.times[0] == 0.0


def test_cli_calibrate(tmp_path, capsys):
    rc = main(["calibrate", "taylor_green", "--param", "h_ratio", "--target", "analytic", "--dx", "0.1",
               "--n-steps", "8", "--iterations", "2", "--out", str(tmp_path), "--no-progress", "--fast-compile",
               "--bounds", "h_ratio=1.0:1.8"])
    out = capsys.readouterr().out
    assert rc == 0, out
    assert "calibration of taylor_green: 3 iterations" in out
    with open(tmp_path / "calib_taylor_green.json") as f:
        assert json.load(f)["bounds"]["h_ratio"] == [1.0, 1.8]
    assert (tmp_path / "calib_taylor_green.png").exists() and (tmp_path / "calib_taylor_green.csv").exists()
    assert main(["calibrate", "taylor_green", "--param", "h_ratio", "--bounds", "h_ratio=2:1"]) == 2
    assert "--bounds h_ratio" in capsys.readouterr().err
