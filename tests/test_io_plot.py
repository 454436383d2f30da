"""Pictures of a run: Figure objects only (the global matplotlib backend is never switched, so
notebook plots keep working), diagnostics with the reference data, GIF animations."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys

import numpy as np
import pytest
from PIL import Image

import jsph
from jsph.cli import main


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    out = tmp_path_factory.mktemp("plot")
    scene = jsph.make_scene("dam_break", dx=0.05715 / 6, t_end=0.01)
    return jsph.simulate(scene, out=str(out), n_frames=4, progress=False, png=True).h5_path


def test_no_backend_switch_and_no_pyplot(run):
    """In a fresh interpreter with a non-Agg backend selected, the pictures leave it alone."""
    code = f"""
import sys, matplotlib
matplotlib.use("svg")
from jsph.io.plot import animate, diagnostics_figure, snapshot
snapshot({run!r}, {run + '.png'!r}); diagnostics_figure({run!r}); animate({run!r}, {run + '.gif'!r}, stride=2)
assert matplotlib.get_backend() == "svg", matplotlib.get_backend()
assert "matplotlib.pyplot" not in sys.modules, "pyplot was imported"
print("ok")
"""
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0 and r.stdout.strip() == "ok", r.stderr[-2000:]


def test_diagnostics_figure_panels(run):
    from jsph.io.plot import diagnostics_figure

    # T reaches 0.01 s * sqrt(2 g / a) = 0.185: the point at T = 5 is beyond the run and not drawn
    ref = {"front_Z_over_a": {"x": "T", "x_ref": [0.05, 0.1, 5.0], "y_ref": [1.1, 1.4, 9.0], "label": "experiment"}}
    fig = diagnostics_figure(run, reference=ref)
    titles = [ax.get_title() for ax in fig.axes]
    assert titles[:2] == ["kinetic energy (fluid) [J]", "total mass: relative change"]
    assert "front_Z_over_a" in titles
    ax = fig.axes[titles.index("front_Z_over_a")]
    labels = [ln.get_label() for ln in ax.get_lines()]
    assert labels == ["jsph", "experiment"]
    np.testing.assert_array_equal(ax.get_lines()[1].get_ydata(), [1.1, 1.4])


def test_cli_plot_and_animate(run, tmp_path, capsys):
    png = tmp_path / "d.png"
    assert main(["plot", run, "--out", str(png), "--field", "velocity"]) == 0
    assert Image.open(png).size[0] > 500
    assert os.path.exists(os.path.splitext(run)[0] + "_velocity.png")
    gif = tmp_path / "a.gif"
    assert main(["animate", run, "--out", str(gif), "--field", "pressure"]) == 0
    im = Image.open(gif)
    assert im.n_frames == 5, "one GIF frame per HDF5 frame"
    frames = []
    for k in (0, im.n_frames - 1):
        im.seek(k)
        frames.append(np.asarray(im.convert("RGB"), dtype=np.int16))
    assert np.abs(frames[0] - frames[1]).sum() > 0, "the particles move between first and last frame"


def test_animate_bad_inputs(run, tmp_path, capsys):
    assert main(["animate", run, "--out", str(tmp_path / "a.avi")]) == 2
    assert ".gif or .mp4" in capsys.readouterr().err
    assert main(["animate", run, "--field", "nope", "--out", str(tmp_path / "a.gif")]) == 2
    assert "field" in capsys.readouterr().err
    if shutil.which("ffmpeg") is None:
        assert main(["animate", run, "--out", str(tmp_path / "a.mp4")]) == 2
        assert "ffmpeg" in capsys.readouterr().err
