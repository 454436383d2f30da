"""ParaView output: the XDMF index beside every HDF5 file is read back by VTK's own XDMF reader
(the reader ParaView uses) and the VTU/.pvd export by meshio; both must give the HDF5 arrays
exactly (they reference / copy the same bytes: no tolerance)."""

from __future__ import annotations

import os
import xml.etree.ElementTree as ET

import h5py
import meshio
import numpy as np
import pytest

import jsph
from jsph.cli import main
from jsph.io.vtk import export_vtk
from jsph.io.xdmf import write_xdmf


@pytest.fixture(scope="module")
def walled_run(tmp_path_factory):
    """A tiny dam break (fluid + walls), 3 frames."""
    out = tmp_path_factory.mktemp("paraview")
    scene = jsph.make_scene("dam_break", dx=0.05715 / 6, t_end=0.004)
    s = jsph.simulate(scene, out=str(out), n_frames=2, progress=False, png=False)
    return s.h5_path


def _vtk_frames(xdmf_path):
    from vtkmodules.util.numpy_support import vtk_to_numpy
    from vtkmodules.vtkCommonExecutionModel import vtkStreamingDemandDrivenPipeline
    from vtkmodules.vtkIOXdmf2 import vtkXdmfReader

    r = vtkXdmfReader()
    r.SetFileName(xdmf_path)
    r.UpdateInformation()
    times = r.GetOutputInformation(0).Get(vtkStreamingDemandDrivenPipeline.TIME_STEPS())
    for t in times:
        r.UpdateTimeStep(t)
        grid = r.GetOutputDataObject(0)
        pd = grid.GetPointData()
        arrays = {pd.GetArrayName(k): vtk_to_numpy(pd.GetArray(k)) for k in range(pd.GetNumberOfArrays())}
        yield t, vtk_to_numpy(grid.GetPoints().GetData()), arrays


def test_xdmf_beside_h5_read_by_vtk(walled_run):
    xdmf = os.path.splitext(walled_run)[0] + ".xdmf"
    assert os.path.exists(xdmf)
    with h5py.File(walled_run, "r") as f:
        times = f["time"][:]
        frames = list(_vtk_frames(xdmf))
        assert len(frames) == len(times) == 3
        for i, (t, pts, arrays) in enumerate(frames):
            assert t == times[i]
            x = f["particles/position"][i]
            np.testing.assert_array_equal(pts[:, :2], x)  # 2D: XY geometry, z = 0
            assert np.all(pts[:, 2] == 0)
            for k in ("density", "pressure", "mass", "h", "kind", "material"):
                np.testing.assert_array_equal(arrays[k], f["particles"][k][i])
            np.testing.assert_array_equal(arrays["velocity"][:, :2], f["particles/velocity"][i])
        kind = frames[0][2]["kind"]
        assert set(np.unique(kind)) == {0, 1}, "fluid and walls are told apart by the kind attribute"


def test_xdmf_references_hdf5_without_copy(walled_run):
    xdmf = os.path.splitext(walled_run)[0] + ".xdmf"
    assert os.path.getsize(xdmf) < os.path.getsize(walled_run) / 2 or os.path.getsize(xdmf) < 50_000
    items = [e for e in ET.parse(xdmf).iter("DataItem") if e.get("Format") == "HDF"]
    assert items and all(e.text.strip().split(":/")[0] == os.path.basename(walled_run) for e in items)
    assert all(e.text.strip().split(":/")[1].split("/")[0] in ("particles", "state") for e in items)
    assert not [e for e in ET.parse(xdmf).iter("DataItem") if e.get("Format") == "XML" and len(e.text.split()) > 12]


def test_write_xdmf_again_is_identical(walled_run, tmp_path):
    xdmf = os.path.splitext(walled_run)[0] + ".xdmf"
    again = write_xdmf(walled_run, str(tmp_path / "again.xdmf"))
    a = open(xdmf).read()
    b = open(again).read().replace(os.path.relpath(walled_run, tmp_path), os.path.basename(walled_run))
    assert a == b


def test_vtk_export_read_by_meshio(walled_run, tmp_path):
    pvd = export_vtk(walled_run, str(tmp_path / "vtk"))
    entries = ET.parse(pvd).getroot().find("Collection").findall("DataSet")
    with h5py.File(walled_run, "r") as f:
        assert [float(e.get("timestep")) for e in entries] == list(f["time"][:])
        for i, e in enumerate(entries):
            m = meshio.read(os.path.join(os.path.dirname(pvd), e.get("file")))
            np.testing.assert_array_equal(m.points[:, :2], f["particles/position"][i])
            for k in ("density", "pressure", "mass", "h", "kind"):
                np.testing.assert_array_equal(m.point_data[k], f["particles"][k][i])
            np.testing.assert_array_equal(m.point_data["velocity"][:, :2], f["particles/velocity"][i])
            assert m.cells[0].type == "vertex" and len(m.cells[0].data) == len(m.points)


def test_cli_export(walled_run, tmp_path, capsys):
    assert main(["export", walled_run, "--vtk", "--out", str(tmp_path / "v"), "--stride", "2"]) == 0
    assert sorted(os.listdir(tmp_path / "v")) == ["dam_break.pvd", "dam_break_0000.vtu", "dam_break_0002.vtu"]
    assert main(["export", str(tmp_path / "missing.h5"), "--vtk"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("jsph: error: file") and "not found" in err[0]
