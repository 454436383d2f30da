"""Bubble diagnostics per output frame (host side, NumPy): the light phase (material >= 1) of a frame.

bubble_centroid [d]      volume-weighted mean position of the light phase, V_i = m_i / rho_i
bubble_rise_velocity     volume-weighted mean vertical velocity of the light phase
bubble_volume            sum of V_i over the light phase (area in 2D)
material_mass [M]        total mass per material (fluid rows)
bubble_circularity (2D)  perimeter of the area-equivalent circle / perimeter of the bubble (Hysing et al.
                         2009): both from the 0.5 contour of the Shepard-smoothed colour field
                         c(x) = sum_j V_j c_j W(x - x_j, h_j) / sum_j V_j W(x - x_j, h_j) on a grid of spacing
                         dx_min / 2 (contour lines by marching squares, ``contourpy``; area by the shoelace
                         formula, perimeter = total length of the lines: a fragmented bubble counts all pieces)
"""

from __future__ import annotations

import numpy as np


def _cubic(q):
    """Cubic-spline kernel shape (unnormalised; Shepard weights need no normalisation), support q < 2."""
    return np.where(q < 1, 1 - 1.5 * q**2 + 0.75 * q**3, np.where(q < 2, 0.25 * (2 - q) ** 3, 0.0))


def colour_field(x, volume, colour, h, grid_x, grid_y):
    """Shepard colour on the grid points (2D); 0 where no particle is within 2 h."""
    from scipy.spatial import cKDTree

    pts = np.stack([grid_x.ravel(), grid_y.ravel()], axis=1)
    # every (grid point, particle) pair closer than 2 h_max, as one sparse matrix (no per-point Python loop)
    pairs = cKDTree(pts).sparse_distance_matrix(cKDTree(x), 2.0 * float(h.max()), output_type="coo_matrix")
    w = volume[pairs.col] * _cubic(pairs.data / h[pairs.col])
    num = np.bincount(pairs.row, w * colour[pairs.col], minlength=len(pts))
    den = np.bincount(pairs.row, w, minlength=len(pts))
    return np.where(den > 0, num / np.where(den > 0, den, 1.0), 0.0).reshape(grid_x.shape)


def contour_measures(field, grid_x, grid_y, level=0.5):
    """(area, perimeter) of the ``level`` contour lines of a 2D field (closed lines: shoelace area)."""
    import contourpy

    gen = contourpy.contour_generator(grid_x, grid_y, field)
    area = perim = 0.0
    for line in gen.lines(level):
        seg = np.diff(line, axis=0)
        perim += float(np.sum(np.linalg.norm(seg, axis=1)))
        xs, ys = line[:, 0], line[:, 1]
        area += 0.5 * float(np.sum(xs[:-1] * ys[1:] - xs[1:] * ys[:-1]))
    return abs(area), perim


def circularity(x, volume, colour, h, dx_min):
    """2 sqrt(pi A) / P of the colour contour (NaN without a closed light region)."""
    light = colour > 0.5
    if not light.any():
        return float("nan")
    lo = x[light].min(axis=0) - 3 * h.max()
    hi = x[light].max(axis=0) + 3 * h.max()
    step = 0.5 * dx_min
    gx, gy = np.meshgrid(np.arange(lo[0], hi[0] + step, step), np.arange(lo[1], hi[1] + step, step), indexing="xy")
    near = np.all((x > lo - 3 * h.max()) & (x < hi + 3 * h.max()), axis=1)
    field = colour_field(x[near], volume[near], colour[near], h[near], gx, gy)
    area, perim = contour_measures(field, gx, gy)
    return float(2 * np.sqrt(np.pi * area) / perim) if perim > 0 else float("nan")


def bubble_diagnostics(frame, n_fluid: int, n_materials: int, dx_min: float, *, shape: bool = True) -> dict:
    """The diagnostics of the module docstring for one frame (dict of NumPy arrays as in the HDF5 file)."""
    x = np.asarray(frame["position"][:n_fluid], np.float64)
    v = np.asarray(frame["velocity"][:n_fluid], np.float64)
    m = np.asarray(frame["mass"][:n_fluid], np.float64)
    rho = np.asarray(frame["density"][:n_fluid], np.float64)
    mat = np.asarray(frame["material"][:n_fluid])
    vol = m / rho
    light = mat >= 1
    out = {"material_mass": np.array([np.sum(m[mat == k]) for k in range(n_materials)])}
    if light.any():
        w = vol[light] / np.sum(vol[light])
        out["bubble_centroid"] = np.sum(x[light] * w[:, None], axis=0)
        out["bubble_rise_velocity"] = float(np.sum(v[light, -1] * w))
        out["bubble_volume"] = float(np.sum(vol[light]))
    if shape and x.shape[1] == 2:
        out["bubble_circularity"] = circularity(x, vol, light.astype(float),
                                                np.asarray(frame["h"][:n_fluid], np.float64), dx_min)
    return out
