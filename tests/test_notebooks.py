"""The notebooks run end to end at a small size (JSPH_NOTEBOOK_SIZE=small) and are committed with
their outputs (so GitHub and the docs site show the plots)."""

from __future__ import annotations

import os

import nbformat
import pytest
from nbclient import NotebookClient
from nbclient.exceptions import CellExecutionError

HERE = os.path.dirname(os.path.abspath(__file__))
NOTEBOOKS = os.path.join(HERE, "..", "notebooks")

#: notebook -> words its printed output must contain, files it must leave (relative to its folder)
EXPECT = {
    "quickstart.ipynb": (["particles", "front Z/a at the last frame"],
                         ["results/notebook_quickstart/dam_break.xdmf", "results/notebook_quickstart/dam_break.gif"]),
    "graded_variable_h.ipynb": (["3x graded", "mass drift"], ["results/notebook_graded/fixed/column_on_block.h5"]),
    "batch_sweep.ipynb": (["runs in", "s/run"], []),
}


def _run(name, tmp_path, monkeypatch):
    monkeypatch.setenv("JSPH_NOTEBOOK_SIZE", "small")
    nb = nbformat.read(os.path.join(NOTEBOOKS, name), as_version=4)
    client = NotebookClient(nb, timeout=600, kernel_name="python3", resources={"metadata": {"path": str(tmp_path)}})
    try:
        client.execute()
    except CellExecutionError as e:  # show the failing cell's output
        pytest.fail(f"{name} failed: {e}")
    return nb


def _text(nb) -> str:
    return "\n".join(o.get("text", "") for c in nb.cells if c.cell_type == "code" for o in c.get("outputs", []))


def _images(nb) -> int:
    return sum("image/png" in o.get("data", {}) or "image/gif" in o.get("data", {})
               for c in nb.cells if c.cell_type == "code" for o in c.get("outputs", []))


@pytest.mark.parametrize("name", sorted(EXPECT))
def test_notebook_runs_small(name, tmp_path, monkeypatch):
    nb = _run(name, tmp_path, monkeypatch)
    words, files = EXPECT[name]
    text = _text(nb)
    for w in words:
        assert w in text, (w, text[-2000:])
    for f in files:
        assert (tmp_path / f).exists(), f
    assert _images(nb) >= 1, "the notebook shows its plots"


@pytest.mark.parametrize("name", sorted(EXPECT) + ["calibrate_h_ratio.ipynb"])
def test_notebook_committed_with_outputs(name):
    """Every code cell was executed (in order) and the committed notebook holds its figures."""
    nb = nbformat.read(os.path.join(NOTEBOOKS, name), as_version=4)
    code = [c for c in nb.cells if c.cell_type == "code"]
    counts = [c.get("execution_count") for c in code]
    assert all(isinstance(n, int) for n in counts), f"{name}: unexecuted cells"
    assert counts == sorted(counts), f"{name}: cells executed out of order"
    assert not [o for c in code for o in c.get("outputs", []) if o.get("output_type") == "error"]
    assert _images(nb) >= 1, f"{name}: no figure in the committed outputs"
