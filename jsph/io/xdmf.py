"""XDMF beside every HDF5 file: ParaView / VisIt open ``DIR/SCENE.xdmf`` directly (host side).

The XDMF file is a small XML index into the HDF5 datasets, not a copy: frame ``i`` of the
temporal collection is a ``Polyvertex`` grid whose geometry and point attributes are hyperslabs
``[i, :, ...]`` of ``/particles/<field>`` (and of any per-particle ``/state/<field>``). Fluid, walls
and bodies are told apart by the point attribute ``kind`` (0 fluid, 1 wall, 2 body; in ParaView:
Threshold on ``kind``) and ``material``. 2D runs use ``GeometryType="XY"``; 2D vectors are written
with 2 components.

``FrameWriter`` rewrites the index after every frame (atomically), so a viewer that reloads the
file sees the frames written so far.
"""

from __future__ import annotations

import os
from xml.sax.saxutils import escape

import h5py
import numpy as np

#: number types of XDMF DataItems
_NUMBER = {"f": "Float", "i": "Int", "u": "UInt"}


def xdmf_path_for(h5_path: str) -> str:
    return os.path.splitext(h5_path)[0] + ".xdmf"


def xdmf_text(h5_name: str, times, fields: dict, *, groups=("particles", "state")) -> str:
    """XDMF 3 text for ``len(times)`` frames of the HDF5 file ``h5_name`` (a path relative to the
    XDMF file). ``fields``: {"group/name": (per_frame_shape, numpy dtype)}, must hold
    "particles/position" [N, d]; fields whose first axis is not N are left out."""
    pos_shape, pos_dtype = fields["particles/position"]
    n, d = pos_shape
    out = ['<?xml version="1.0" ?>', '<Xdmf Version="3.0" xmlns:xi="http://www.w3.org/2001/XInclude">',
           "  <Domain>", '    <Grid Name="particles" GridType="Collection" CollectionType="Temporal">']
    attrs = [(k, s, t) for k, (s, t) in sorted(fields.items())
             if k != "particles/position" and k.split("/")[0] in groups and len(s) in (1, 2) and s[0] == n]
    for i, t in enumerate(times):
        out.append(f'      <Grid Name="frame_{i}" GridType="Uniform">')
        out.append(f'        <Time Value="{float(t)!r}"/>')
        out.append(f'        <Topology TopologyType="Polyvertex" NumberOfElements="{n}" NodesPerElement="1"/>')
        out.append(f'        <Geometry GeometryType="{"XYZ" if d == 3 else "XY"}">')
        out += _slab(h5_name, "particles/position", i, pos_shape, pos_dtype, "          ", len(times))
        out.append("        </Geometry>")
        for key, shape, dtype in attrs:
            kind = "Scalar" if len(shape) == 1 else "Vector"
            out.append(f'        <Attribute Name="{escape(key.split("/")[-1])}" AttributeType="{kind}" Center="Node">')
            out += _slab(h5_name, key, i, shape, dtype, "          ", len(times))
            out.append("        </Attribute>")
        out.append("      </Grid>")
    out += ["    </Grid>", "  </Domain>", "</Xdmf>", ""]
    return "\n".join(out)


def _slab(h5_name, key, i, shape, dtype, ind, n_frames):
    dtype = np.dtype(dtype)
    full = " ".join(str(s) for s in shape)
    rank = len(shape) + 1
    number = _NUMBER.get(dtype.kind, "Float")
    return [f'{ind}<DataItem ItemType="HyperSlab" Dimensions="{full}" Type="HyperSlab">',
            f'{ind}  <DataItem Dimensions="3 {rank}" Format="XML">',
            f"{ind}    {i} " + " ".join(["0"] * (rank - 1)),
            f"{ind}    " + " ".join(["1"] * rank),
            f"{ind}    1 {full}",
            f"{ind}  </DataItem>",
            f'{ind}  <DataItem Dimensions="{n_frames} {full}" NumberType="{number}" Precision="{dtype.itemsize}" '
            f'Format="HDF">{escape(h5_name)}:/{key}</DataItem>',
            f"{ind}</DataItem>"]


def write_xdmf_index(h5_path: str, times, fields: dict, xdmf_path: str | None = None) -> str:
    """Write the XDMF index of ``h5_path`` (atomically); returns its path."""
    xdmf_path = xdmf_path or xdmf_path_for(h5_path)
    rel = os.path.relpath(os.path.abspath(h5_path), os.path.dirname(os.path.abspath(xdmf_path)))
    text = xdmf_text(rel, times, fields)
    tmp = xdmf_path + ".tmp"
    with open(tmp, "w") as f:
        f.write(text)
    os.replace(tmp, xdmf_path)
    return xdmf_path


def write_xdmf(h5_path: str, xdmf_path: str | None = None) -> str:
    """(Re)write the XDMF index of an existing jsph HDF5 file (e.g. one written before XDMF existed)."""
    from .hdf5 import open_h5

    with open_h5(h5_path) as f:
        n = int(f["time"].shape[0])
        times = f["time"][:n]
        fields = {}
        for g in ("particles", "state"):
            if g in f:
                for k, ds in f[g].items():
                    if isinstance(ds, h5py.Dataset) and ds.ndim >= 1:
                        fields[f"{g}/{k}"] = (ds.shape[1:], ds.dtype)
    if "particles/position" not in fields:
        raise ValueError(f"xdmf: {h5_path!r} holds no /particles/position")
    return write_xdmf_index(h5_path, times, fields, xdmf_path)
