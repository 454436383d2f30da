"""The calibration notebook runs end to end at a small size (JSPH_NOTEBOOK_SIZE=small)."""

import os

import nbformat
import pytest
from nbclient import NotebookClient
from nbclient.exceptions import CellExecutionError

HERE = os.path.dirname(os.path.abspath(__file__))
NOTEBOOK = os.path.join(HERE, "..", "notebooks", "calibrate_h_ratio.ipynb")


def test_calibrate_notebook_runs_small(tmp_path, monkeypatch):
    monkeypatch.setenv("JSPH_NOTEBOOK_SIZE", "small")
    nb = nbformat.read(NOTEBOOK, as_version=4)
    client = NotebookClient(nb, timeout=600, kernel_name="python3", resources={"metadata": {"path": str(tmp_path)}})
    try:
        client.execute()
    except CellExecutionError as e:  # show the failing cell's output
        pytest.fail(f"notebook failed: {e}")
    text = "\n".join(o.get("text", "") for c in nb.cells if c.cell_type == "code" for o in c.get("outputs", []))
    assert "calibration of taylor_green" in text
    assert "sweep minimum at h_ratio" in text
    assert (tmp_path / "results" / "notebook_calibrate" / "calib_taylor_green.json").exists()
