"""2D polygons for rigid bodies: dummy-particle layers along the edges, inside test, mass properties.

A body of the Adami et al. (2012) wall BC needs a few layers of dummy particles below its surface
(the fluid's kernel support, ``layers`` deep). Particles are laid in rows PARALLEL to each edge (at
depths (k + 1/2) dx, k < layers, and spacing ~dx along the edge), so a slanted face such as a wedge's
is smooth, not a staircase; rows of neighbouring edges that meet at a corner are thinned so that no
two particles are closer than ``min_gap`` dx. Vertices are counter-clockwise or clockwise (either).
"""

from __future__ import annotations

import numpy as np


def _ccw(vertices) -> np.ndarray:
    v = np.asarray(vertices, np.float64).reshape(-1, 2)
    if len(v) < 3:
        raise ValueError(f"polygon: needs at least 3 vertices, got {len(v)}")
    if not np.all(np.isfinite(v)):
        raise ValueError("polygon: vertices must be finite")
    area2 = np.sum(v[:, 0] * np.roll(v[:, 1], -1) - np.roll(v[:, 0], -1) * v[:, 1])
    if abs(area2) < 1e-300:
        raise ValueError("polygon: vertices enclose no area")
    return v if area2 > 0 else v[::-1].copy()


def polygon_contains(vertices, points) -> np.ndarray:
    """[N] bool: point strictly inside the polygon (even-odd ray casting)."""
    v = np.asarray(vertices, np.float64).reshape(-1, 2)
    x, y = np.asarray(points, np.float64).reshape(-1, 2).T
    inside = np.zeros(len(x), bool)
    for (x0, y0), (x1, y1) in zip(v, np.roll(v, -1, axis=0)):
        crosses = (y0 > y) != (y1 > y)
        with np.errstate(divide="ignore", invalid="ignore"):
            xc = x0 + (y - y0) * (x1 - x0) / (y1 - y0)
        inside ^= crosses & (x < xc)
    return inside


def polygon_distance(vertices, points) -> np.ndarray:
    """[N] distance from each point to the polygon's boundary."""
    v = np.asarray(vertices, np.float64).reshape(-1, 2)
    p = np.asarray(points, np.float64).reshape(-1, 2)
    best = np.full(len(p), np.inf)
    for a, b in zip(v, np.roll(v, -1, axis=0)):
        ab = b - a
        t = np.clip(((p - a) @ ab) / max(float(ab @ ab), 1e-300), 0.0, 1.0)
        best = np.minimum(best, np.linalg.norm(p - (a + t[:, None] * ab), axis=1))
    return best


def polygon_properties(vertices) -> tuple[float, np.ndarray, float]:
    """(area, centroid [2], polar second moment of area about the centroid J = int r^2 dA)."""
    v = _ccw(vertices)
    x0, y0 = v[:, 0], v[:, 1]
    x1, y1 = np.roll(x0, -1), np.roll(y0, -1)
    c = x0 * y1 - x1 * y0
    area = 0.5 * np.sum(c)
    cx = np.sum((x0 + x1) * c) / (6 * area)
    cy = np.sum((y0 + y1) * c) / (6 * area)
    ixx = np.sum((y0**2 + y0 * y1 + y1**2) * c) / 12  # about the origin
    iyy = np.sum((x0**2 + x0 * x1 + x1**2) * c) / 12
    j = ixx + iyy - area * (cx**2 + cy**2)
    return float(area), np.array([cx, cy]), float(j)


def polygon_layers(vertices, dx: float, layers: int, min_gap: float = 0.6) -> np.ndarray:
    """Dummy particles [N, 2] in ``layers`` rows below every edge (see the module docstring)."""
    v = _ccw(vertices)
    pts = []
    for a, b in zip(v, np.roll(v, -1, axis=0)):
        edge = b - a
        length = float(np.linalg.norm(edge))
        if length == 0:
            continue
        t_hat = edge / length
        n_in = np.array([-t_hat[1], t_hat[0]])  # inward normal of a counter-clockwise polygon
        n = max(1, int(round(length / dx)))
        s = (np.arange(n) + 0.5) * length / n
        for k in range(layers):
            pts.append(a + s[:, None] * t_hat + (k + 0.5) * dx * n_in)
    cand = np.concatenate(pts)
    cand = cand[polygon_contains(v, cand) & (polygon_distance(v, cand) > 0.25 * dx)]
    # rows of edges meeting at a corner overlap there: keep a point only if it is min_gap dx from those kept
    keep: list[np.ndarray] = []
    cell = {}
    for q in cand[np.argsort(polygon_distance(v, cand), kind="stable")]:  # surface rows first
        key = tuple(np.floor(q / dx).astype(int))
        near = [keep[i] for dxk in (-1, 0, 1) for dyk in (-1, 0, 1)
                for i in cell.get((key[0] + dxk, key[1] + dyk), ())]
        if near and np.min(np.linalg.norm(np.asarray(near) - q, axis=1)) < min_gap * dx:
            continue
        cell.setdefault(key, []).append(len(keep))
        keep.append(q)
    return np.asarray(keep).reshape(-1, 2)
