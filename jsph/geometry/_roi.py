"""Regions of interest (ROI) of the graded fill, chosen by instance.

Every ROI is an axis-aligned box R (possibly degenerate: a point, a segment, a plane; bounds may be
infinite) plus which side of its surface is filled:

- ``fill="outside"``: layers grow outwards from R with the Chebyshev (L-infinity) distance
  max_a max(R_lo_a - x_a, x_a - R_hi_a, 0); a solid R is left empty (a body).
- ``fill="inside"``: layers grow inwards from the selected faces of R (all faces, or e.g. the free
  surface faces ``("+x", "+y")`` of a water column); distance = min over those faces of x's
  distance to the face.
- ``fill="both"``: both (a bubble: the gas inside is filled as well).

The level sets of these distances are boxes, so every layer is a box minus a box and splits
exactly into slabs; that is what lets :func:`jsph.geometry.graded_fill` tile the region exactly in
2D and 3D with no gaps or overlaps (see ``_graded_fill.py``). Circles and spheres are represented
by their bounding box with a fine band deep enough that the whole curved surface is fine.
"""

from __future__ import annotations

import dataclasses
from typing import NamedTuple

import numpy as np

_AXES = "xyz"


class ShellSpec(NamedTuple):
    """What the fill needs from an ROI, resolved for one fill box (internal)."""

    lo: np.ndarray  # R's lower corner [d] (may be -inf)
    hi: np.ndarray  # R's upper corner [d] (may be +inf)
    faces: np.ndarray  # [d, 2] bool: faces (axis, lower/upper) the inside layers start from
    inside: bool  # fill R (inside layers)
    outside: bool  # fill the fill box minus R (outside layers)
    band_inside: float  # extra fine-band width inside R
    band_outside: float  # extra fine-band width outside R


def _parse_faces(faces, dim: int, where: str) -> np.ndarray:
    sel = np.zeros((dim, 2), bool)
    if isinstance(faces, str) and faces == "all":
        sel[:] = True
        return sel
    if isinstance(faces, str):
        faces = (faces,)
    valid = [s + _AXES[a] for a in range(dim) for s in "-+"]
    for f in faces:
        if f not in valid:
            raise ValueError(f"{where}: faces must be 'all' or a subset of {valid}, got {f!r}")
        sel[_AXES.index(f[1]), 0 if f[0] == "-" else 1] = True
    if not sel.any():
        raise ValueError(f"{where}: faces must name at least one face of {valid}")
    return sel


def _check_fill(fill: str, where: str) -> None:
    if fill not in ("inside", "outside", "both"):
        raise ValueError(f"{where}: fill must be 'inside', 'outside' or 'both', got {fill!r}")


class AbstractROI:
    """A region of interest: resolves to a :class:`ShellSpec` for a fill box ``[lo, hi]``."""

    def spec(self, lo: np.ndarray, hi: np.ndarray) -> ShellSpec:  # pragma: no cover - abstract
        raise NotImplementedError

    def distance(self, position, lo=None, hi=None) -> np.ndarray:
        """Distance [N] from the ROI's fine zone in the metric the layers follow (Chebyshev).

        Inside a :class:`Sphere`'s bounding box the inner fine band that holds the curved surface
        is subtracted, so spacing grows with this distance for every ROI.

        ``lo``/``hi`` (the fill box) are needed only by ROIs that default to it (``BoxSurface()``).
        """
        x = np.asarray(position, np.float64)
        d = x.shape[1]
        lo = np.full(d, -np.inf) if lo is None else np.asarray(lo, np.float64)
        hi = np.full(d, np.inf) if hi is None else np.asarray(hi, np.float64)
        s = self.spec(lo, hi)
        out = np.max(np.maximum(np.maximum(s.lo - x, x - s.hi), 0.0), axis=1)
        to_face = np.stack([x - s.lo, s.hi - x], axis=-1)  # [N, d, 2]
        to_face = np.where(s.faces[None], to_face, np.inf)
        inside = np.min(to_face.reshape(len(x), -1), axis=1)
        inside = np.maximum(inside - s.band_inside, 0.0)
        return np.where(out > 0, np.maximum(out - s.band_outside, 0.0), inside if s.inside else out)


@dataclasses.dataclass(frozen=True)
class BoxSurface(AbstractROI):
    """The surface of the box ``[lo, hi]`` (default: the fill box itself), refined on ``fill`` sides.

    faces  'all', or the faces the inside layers start from, e.g. ``("+x", "+y")`` for a water
           column whose top and front are free surfaces (its bottom front corner, the toe of the
           surge, is then fine too); only with ``fill="inside"``.
    fill   'inside', 'outside' or 'both' (see the module docstring).
    """

    lo: tuple | None = None
    hi: tuple | None = None
    faces: str | tuple = "all"
    fill: str = "inside"

    def spec(self, lo, hi) -> ShellSpec:
        where = "BoxSurface"
        _check_fill(self.fill, where)
        d = len(lo)
        rlo = np.asarray(lo if self.lo is None else self.lo, np.float64).reshape(d)
        rhi = np.asarray(hi if self.hi is None else self.hi, np.float64).reshape(d)
        if np.any(rhi < rlo):
            raise ValueError(
                f"{where}: need lo <= hi on every axis, got lo={rlo.tolist()}, hi={rhi.tolist()}"
            )
        faces = _parse_faces(self.faces, d, where)
        if not faces.all() and self.fill != "inside":
            raise ValueError(
                f"{where}: a subset of faces needs fill='inside' (outside layers grow from "
                f"every face), got faces={self.faces!r}, fill={self.fill!r}"
            )
        return ShellSpec(
            rlo, rhi, faces, self.fill in ("inside", "both"), self.fill in ("outside", "both"), 0.0, 0.0
        )


@dataclasses.dataclass(frozen=True)
class Point(AbstractROI):
    """A point ``p``; layers are square (cubic) frames around it."""

    p: tuple

    def spec(self, lo, hi) -> ShellSpec:
        p = np.asarray(self.p, np.float64).reshape(len(lo))
        return ShellSpec(p, p.copy(), np.ones((len(lo), 2), bool), False, True, 0.0, 0.0)


@dataclasses.dataclass(frozen=True)
class Plane(AbstractROI):
    """The line (2D) or plane (3D) ``x[axis] = value``, refined on both sides (rows/slabs)."""

    axis: int
    value: float

    def spec(self, lo, hi) -> ShellSpec:
        d = len(lo)
        if not (isinstance(self.axis, int | np.integer) and -d <= self.axis < d):
            raise ValueError(f"Plane: axis must be an integer in [0, {d - 1}], got {self.axis!r}")
        rlo, rhi = np.full(d, -np.inf), np.full(d, np.inf)
        rlo[self.axis] = rhi[self.axis] = float(self.value)
        return ShellSpec(rlo, rhi, np.ones((d, 2), bool), False, True, 0.0, 0.0)


@dataclasses.dataclass(frozen=True)
class Sphere(AbstractROI):
    """A circle (2D) or sphere (3D) surface, e.g. a bubble.

    Represented by its bounding box [c - r, c + r]: the layers outside start at the box (which the
    sphere touches at the face centres) and the layers inside start from the box faces with an
    extra fine band of (1 - 1/sqrt(d)) r, the deepest the sphere gets below its bounding box, so the
    whole curved surface lies in dx_min particles. ``fill`` as in :class:`BoxSurface`.
    """

    centre: tuple
    radius: float
    fill: str = "both"

    def spec(self, lo, hi) -> ShellSpec:
        _check_fill(self.fill, "Sphere")
        d = len(lo)
        if not float(self.radius) > 0:
            raise ValueError(f"Sphere: radius must be > 0, got {self.radius!r}")
        c = np.asarray(self.centre, np.float64).reshape(d)
        r = float(self.radius)
        return ShellSpec(
            c - r,
            c + r,
            np.ones((d, 2), bool),
            self.fill in ("inside", "both"),
            self.fill in ("outside", "both"),
            (1.0 - 1.0 / np.sqrt(d)) * r,
            0.0,
        )
