"""``jsph export FILE.h5 --vtk``: a VTU file per frame plus a ParaView ``.pvd`` time series (host side).

For tools without XDMF. Each ``SCENE_NNNN.vtu`` is an UnstructuredGrid of N vertex cells with every
per-particle field of the frame as point data (vectors padded to 3 components, as VTK expects; the
2D positions get z = 0), written as base64 binary (VTK XML, UInt64 headers) with NumPy only.
"""

from __future__ import annotations

import base64
import os
from xml.sax.saxutils import escape

import numpy as np

from .hdf5 import open_h5

_VTK_TYPES = {"f4": "Float32", "f8": "Float64", "i4": "Int32", "i8": "Int64", "u1": "UInt8", "i1": "Int8",
              "u4": "UInt32", "u8": "UInt64", "i2": "Int16", "u2": "UInt16"}


def _b64(a: np.ndarray) -> str:
    raw = np.ascontiguousarray(a).astype(a.dtype.newbyteorder("<"), copy=False).tobytes()
    return base64.b64encode(np.uint64(len(raw)).tobytes() + raw).decode("ascii")


def _array_xml(name: str, a: np.ndarray) -> str:
    a = np.asarray(a)
    if a.dtype.kind == "b":
        a = a.astype(np.uint8)
    key = a.dtype.str[1:]
    if key not in _VTK_TYPES:
        a, key = a.astype(np.float64), "f8"
    comps = "" if a.ndim == 1 else f' NumberOfComponents="{a.shape[1]}"'
    return f'<DataArray type="{_VTK_TYPES[key]}" Name="{escape(name)}"{comps} format="binary">{_b64(a)}</DataArray>'


def _pad3(a: np.ndarray) -> np.ndarray:
    if a.ndim == 2 and a.shape[1] < 3:
        return np.concatenate([a, np.zeros((a.shape[0], 3 - a.shape[1]), a.dtype)], axis=1)
    return a


def vtu_text(fields: dict) -> str:
    """VTU (XML, binary base64) of one frame: ``fields['position']`` [N, d] plus point data."""
    x = _pad3(np.asarray(fields["position"]))
    n = x.shape[0]
    point_data = [_array_xml(k, _pad3(np.asarray(v))) for k, v in sorted(fields.items())
                  if k != "position" and np.ndim(v) in (1, 2) and np.shape(v)[0] == n]
    return "\n".join([
        '<?xml version="1.0"?>',
        '<VTKFile type="UnstructuredGrid" version="1.0" byte_order="LittleEndian" header_type="UInt64">',
        "  <UnstructuredGrid>",
        f'    <Piece NumberOfPoints="{n}" NumberOfCells="{n}">',
        "      <Points>", "        " + _array_xml("Points", x), "      </Points>",
        "      <Cells>",
        "        " + _array_xml("connectivity", np.arange(n, dtype=np.int64)),
        "        " + _array_xml("offsets", np.arange(1, n + 1, dtype=np.int64)),
        "        " + _array_xml("types", np.full(n, 1, np.uint8)),  # VTK_VERTEX
        "      </Cells>",
        "      <PointData>", *("        " + p for p in point_data), "      </PointData>",
        "    </Piece>", "  </UnstructuredGrid>", "</VTKFile>", ""])


def export_vtk(h5_path: str, out_dir: str | None = None, *, stride: int = 1) -> str:
    """Write ``out_dir/SCENE_NNNN.vtu`` for every ``stride``-th frame and ``out_dir/SCENE.pvd``;
    returns the .pvd path. ``out_dir`` defaults to ``DIR/SCENE_vtk`` beside the HDF5 file."""
    if stride < 1:
        raise ValueError(f"stride: must be >= 1, got {stride}")
    base = os.path.splitext(os.path.basename(h5_path))[0]
    out_dir = out_dir or os.path.join(os.path.dirname(os.path.abspath(h5_path)), f"{base}_vtk")
    os.makedirs(out_dir, exist_ok=True)
    entries = []
    with open_h5(h5_path) as f:
        n = int(f["time"].shape[0])
        if n == 0:
            raise ValueError(f"export: {h5_path!r} holds no frame")
        groups = [g for g in ("particles", "state") if g in f]
        for i in range(0, n, stride):
            fields = {k: f[g][k][i] for g in groups for k in f[g] if f[g][k].ndim >= 2}
            name = f"{base}_{i:04d}.vtu"
            with open(os.path.join(out_dir, name), "w") as out:
                out.write(vtu_text(fields))
            entries.append((float(f["time"][i]), name))
    pvd = os.path.join(out_dir, f"{base}.pvd")
    lines = ['<?xml version="1.0"?>', '<VTKFile type="Collection" version="1.0" byte_order="LittleEndian">',
             "  <Collection>"]
    lines += [f'    <DataSet timestep="{t!r}" group="" part="0" file="{escape(name)}"/>' for t, name in entries]
    lines += ["  </Collection>", "</VTKFile>", ""]
    with open(pvd, "w") as out:
        out.write("\n".join(lines))
    return pvd
