"""Dummy wall particles around a rectangular tank (Adami et al. 2012 wall layers), uniform or graded."""

from __future__ import annotations

import math

import numpy as np

from ..geometry import GradedSet, graded_edges, lattice


def wall_layers_needed(kappa: float, h_ratio: float) -> int:
    """Layers so that a fluid particle at the wall has a full kernel support: ceil(kappa h / dx)."""
    return int(math.ceil(kappa * h_ratio - 1e-9))


def tank_walls(lo, hi, dx: float, layers: int, *, open_top: bool = True, open_axes=()) -> np.ndarray:
    """Wall particles in a shell of ``layers`` * dx around the box [lo, hi] ([M, d]).

    The fluid region [lo, hi] is left empty; ``open_top`` leaves the last axis open upwards
    (no lid); axes in ``open_axes`` (periodic ones) get no walls.
    """
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    d = lo.size
    pad = layers * dx
    wlo = np.array([lo[a] if a in open_axes else lo[a] - pad for a in range(d)])
    whi = np.array([hi[a] if a in open_axes else hi[a] + pad for a in range(d)])
    if open_top:
        whi[-1] = hi[-1]
    x = lattice(wlo, whi, dx)
    eps = 1e-9 * dx
    inside = np.all((x > lo - eps) & (x < hi + eps), axis=1)
    return x[~inside]


def graded_tank_walls(lo, hi, spacing, layers: int, *, dx_min: float, open_top: bool = True) -> GradedSet:
    """Graded wall particles around the 2D tank [lo, hi]: each wall follows its own spacing field.

    spacing  callable position [M, 2] -> target spacing [M], evaluated on the tank's inner faces
             (e.g. :func:`jsph.geometry.graded_spacing` of the region the fluid next to the wall is
             fine in), >= ``dx_min``.
    Each wall (floor, left, right, lid unless ``open_top``) is cut along its face into cells whose
    widths w follow ``spacing`` (:func:`jsph.geometry.graded_edges`: exact tiling of the face,
    neighbour ratio ~ the field's growth); each face cell carries ``layers`` square cells w x w into
    the wall, so the wall is ``layers`` of its own spacing deep everywhere and covers the kernel
    support of fluid of the same spacing (the uniform wall's rule, ``wall_layers_needed``). The
    corners are blocks of ``layers`` x ``layers`` cells of the spacing at the corner point. The
    outer boundary is then stepped where the spacing changes, beyond any fluid particle's support.
    Returns ``GradedSet(position [M, 2], spacing [M])``, spacing = cell width (mass rho w^2).
    A spacing that is ``dx_min`` everywhere gives :func:`tank_walls` up to round-off.
    """
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    if lo.size != 2:
        raise ValueError(f"graded_tank_walls: 2D tanks only, got lo={lo.tolist()}")
    x0, y0 = lo
    x1, y1 = hi
    k = np.arange(layers) + 0.5
    xs, ss = [], []

    def along(a, b, at):
        """Face cells on [a, b]: centres and widths; ``at(u)`` maps face coordinates to points."""
        e = graded_edges(a, b, lambda u: spacing(at(u)), dx_min=dx_min)
        return 0.5 * (e[1:] + e[:-1]), np.diff(e)

    def face(a, b, at, normal_axis, base, sign):
        c, w = along(a, b, at)
        depth = base + sign * k[None, :] * w[:, None]  # [cells, layers]
        tang = np.broadcast_to(c[:, None], depth.shape)
        pos = np.stack([depth, tang] if normal_axis == 0 else [tang, depth], axis=-1).reshape(-1, 2)
        xs.append(pos)
        ss.append(np.repeat(w, layers))

    def corner(cx, cy, sx, sy):
        s = float(spacing(np.array([[cx, cy]]))[0])
        g = k * s
        gx, gy = np.meshgrid(cx + sx * g, cy + sy * g, indexing="ij")
        xs.append(np.stack([gx.ravel(), gy.ravel()], axis=1))
        ss.append(np.full(gx.size, s))

    face(x0, x1, lambda u: np.stack([u, np.full_like(u, y0)], 1), 1, y0, -1.0)  # floor
    face(y0, y1, lambda u: np.stack([np.full_like(u, x0), u], 1), 0, x0, -1.0)  # left
    face(y0, y1, lambda u: np.stack([np.full_like(u, x1), u], 1), 0, x1, +1.0)  # right
    corner(x0, y0, -1.0, -1.0)
    corner(x1, y0, +1.0, -1.0)
    if not open_top:
        face(x0, x1, lambda u: np.stack([u, np.full_like(u, y1)], 1), 1, y1, +1.0)  # lid
        corner(x0, y1, -1.0, +1.0)
        corner(x1, y1, +1.0, +1.0)
    return GradedSet(np.concatenate(xs), np.concatenate(ss))


#: a tiling cell is in the first layer along a face when its centre lies closer to it than this many
#: spacings (the first layer's centres sit at ~0.5 spacing, the second's at >= ~1.3 for cells of aspect <= 1.3)
FIRST_LAYER = 0.9


def continued_tank_walls(cells: GradedSet, lo, hi, layers: int, *, open_top: bool = True) -> GradedSet:
    """Graded wall particles around the tank [lo, hi] (2D or 3D) continuing a graded tiling ``cells`` of it
    (particles at cell centres, e.g. the tank's own graded fill, :func:`jsph.geometry.graded_fill`): each cell of
    the tiling's first layer along a closed face is continued into the wall as ``layers`` cells of its own
    shape (tangential position, spacing and normal width 2 x its distance from the face), so along every face
    the wall matches the fluid next to it cell for cell and is ``layers`` of its own spacing deep (the uniform
    wall's rule, ``wall_layers_needed``, for the fluid of that spacing). The faces are done axis by axis, and
    an axis continues the cells of the walls already built as well: the edge and corner blocks are the
    continuation of the first axes' wall cells (in 2D ``layers`` x ``layers`` cells of the corner cell, as
    :func:`graded_tank_walls`). The outer boundary steps where the spacing changes, beyond the support of the
    fluid next to it. A uniform lattice gives :func:`tank_walls`' particles (in another order).
    Returns ``GradedSet(position [M, d], spacing [M])``."""
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    d = lo.size
    x, s = np.asarray(cells.position, float), np.asarray(cells.spacing, float)
    check_faces_tiled(x, s, lo, hi, open_top=open_top)
    k = np.arange(layers) + 0.5
    wx, ws = [], []
    for a in range(d):
        base_x = np.concatenate([x, *wx]) if wx else x
        base_s = np.concatenate([s, *ws]) if ws else s
        for sign, face in closed_faces(lo, hi, a, open_top):
            gap, first = first_layer(base_x, base_s, a, sign, face)
            c, w = base_x[first], 2.0 * gap[first]
            pos = np.repeat(c, layers, axis=0)
            pos[:, a] = (face + sign * k[None, :] * w[:, None]).ravel()
            wx.append(pos)
            ws.append(np.repeat(base_s[first], layers))
    return GradedSet(np.concatenate(wx), np.concatenate(ws))


def check_faces_tiled(x, s, lo, hi, *, open_top: bool, rtol: float = 1e-6):
    """Raise unless the cells (centres ``x`` [N, d], spacing = volume^(1/d) ``s``) tile every closed face of
    the tank [lo, hi] with their first layer: the face areas of its cells, volume / normal width = s^d /
    (2 gap), add up to the face's. A face with a gap (the fluid short of the wall, e.g. a lattice whose edge
    is not a multiple of dx) would get a hole in the walls that continue the cells."""
    d = lo.size
    for a in range(d):
        want = float(np.prod(np.delete(hi - lo, a)))
        for sign, face in closed_faces(lo, hi, a, open_top):
            gap, first = first_layer(x, s, a, sign, face)
            area = float(np.sum(s[first] ** d / (2.0 * gap[first])))
            if abs(area - want) > rtol * want:
                name = ("-" if sign < 0 else "+") + "xyz"[a]
                raise ValueError(f"tank: graded walls continue the fluid's cells, but its first layer "
                                 f"covers {area / want:.4g} of face {name} (need 1): fill the tank with fluid "
                                 f"up to its faces (a uniform patch's edges multiples of dx), or give "
                                 f"uniform walls")


def closed_faces(lo, hi, a: int, open_top: bool):
    """(sign, position) of the tank's faces normal to axis a: -1 at lo[a], +1 at hi[a] (no lid: open_top)."""
    return [(-1.0, lo[a])] + ([] if open_top and a == lo.size - 1 else [(1.0, hi[a])])


def first_layer(x, s, a: int, sign: float, face: float):
    """(gap [N]: distance inside the tank from the face, mask [N]: the cells of its first layer, ``FIRST_LAYER``)."""
    gap = sign * (face - x[:, a])
    return gap, (gap > 0) & (gap < FIRST_LAYER * s)
