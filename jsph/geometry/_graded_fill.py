"""Graded particle fill ("particle diffusion distribution model", Shi et al. 2017).

Construction (nested-box layering): the region of interest (ROI) is an axis-aligned box R (a point,
a segment, a plane, a box surface, the bounding box of a sphere; see ``_roi.py``). Particle layers
are the level sets of the Chebyshev distance to R, so layer k is always ``B_big \\ B_small`` for
two nested axis-aligned boxes: outside R the boxes grow from R to the fill box, inside R they
shrink from the selected faces. On each of the 2d sides (axis, lower/upper) the layer boundaries
follow the 1D law of ``_layers.py``: ``n_band`` layers of dx_min, then x``growth`` per layer up to
dx_max = ratio*dx_min, with whole layers fitted to the side's gap (the residual goes into the
dx_max layers, or stretches the side uniformly), so the last layer ends exactly on the fill-box
face (no slivers). A layer splits exactly into at most 2d slabs; a slab of thickness tau is one
cell thick and is cut into ~L/tau equal cells along each other edge L (the count rounded in log);
which slabs own the layer's corners is chosen per layer (of the d! peeling orders, the one with
the squarest cells). Particles sit at cell centres; spacing = (cell volume)^(1/d).

Why this construction (over a quadtree or a tensor-product stretching):
- exact tiling in 2D and 3D: the cells partition the region, so sum(spacing^d) equals its volume
  to round-off, and no two particles are closer than ~0.9 min(dx_i, dx_j) (measured);
- bounded growth: adjacent layers differ by at most ``growth`` exactly; rounding the cell counts
  of short slabs (the first frames around a point, the ends of a side) adds a few per cent, up to
  ~12 % on a handful of particles (measured in the tests). A quadtree jumps 2x at every level; a
  tensor product has cells of aspect up to ``ratio``;
- self-similar frames: outside a compact ROI the default band delays the growth until the frame
  edges are 2/(growth - 1) layer thicknesses long; from then on every frame has the same cell
  count per edge, so the neighbour ratio is exactly ``growth`` (measured 1.100 at growth 1.1);
- plain NumPy, one Python loop over layers: 1e6 particles in ~0.4 s (2D, 2 cores); deterministic.
Limits: the layers follow box-shaped level sets (square frames around a point, not circles);
circles/spheres are covered through their bounding box plus a fine band; the diagonal ridges of
the frames (where two faces' layers meet) carry the largest kernel-sum density error (~1.5-3 %
at growth 1.1, see the tests/closing note). A periodic axis is periodic-consistent when the ROI
spans it (rows of a plane ROI) or is symmetric about its middle.
"""

from __future__ import annotations

import itertools

import numpy as np

from ._checks import check_box, check_growth, check_positive, check_ratio
from ._lattice import lattice
from ._layers import band_layers, fit_layers
from ._result import GradedSet
from ._roi import AbstractROI, ShellSpec

#: relative size below which a box extent / slab thickness counts as zero
_TINY = 1e-12


def _count(length: np.ndarray, tau: float) -> np.ndarray:
    """Cells along edges of ``length``: floor or ceil of length/tau, whichever width is nearer tau in log."""
    q = length / tau
    n_lo = np.maximum(1, np.floor(q))
    n_hi = np.maximum(1, np.ceil(q))
    return np.where(np.abs(np.log(q / n_lo)) <= np.abs(np.log(n_hi / q)), n_lo, n_hi).astype(np.int64)


def _slab_cells(slab_lo: np.ndarray, slab_hi: np.ndarray, normal: int):
    """Cells of one slab: one cell thick along ``normal``, ~L/tau equal cells along each other edge L."""
    ext = slab_hi - slab_lo
    n = _count(ext, ext[normal])
    n[normal] = 1
    w = ext / n
    axes = [slab_lo[a] + (np.arange(n[a]) + 0.5) * w[a] for a in range(ext.size)]
    grid = np.meshgrid(*axes, indexing="ij")
    x = np.stack([g.ravel() for g in grid], axis=1)
    return x, np.full(x.shape[0], np.exp(np.mean(np.log(w))))


def _slabs(big_lo, big_hi, small_lo, small_hi, order, tiny):
    """Slabs (lo, hi, normal) of ``big \\ small`` (small inside big), peeled axis by axis in ``order``."""
    cur_lo, cur_hi = big_lo.copy(), big_hi.copy()
    slabs = []
    for a in order:
        for s_lo, s_hi in ((cur_lo[a], small_lo[a]), (small_hi[a], cur_hi[a])):
            if s_hi - s_lo <= tiny:
                continue
            lo, hi = cur_lo.copy(), cur_hi.copy()
            lo[a], hi[a] = s_lo, s_hi
            if np.all(hi - lo > tiny):
                slabs.append((lo, hi, a))
        cur_lo[a], cur_hi[a] = small_lo[a], small_hi[a]
        if cur_hi[a] - cur_lo[a] <= tiny:
            break
    return slabs


def _rounding_error(slabs) -> float:
    """Worst |log(cell width / slab thickness)| over the slabs' edges (0 = all cells square)."""
    worst = 0.0
    for lo, hi, a in slabs:
        ext = hi - lo
        n = _count(ext, ext[a])
        worst = max(worst, float(np.max(np.abs(np.log(ext / n / ext[a])))))
    return worst


def _shell_cells(big_lo, big_hi, small_lo, small_hi, scale: float, out: list) -> None:
    """Split ``big \\ small`` into slabs and append their cells.

    Which slab owns the corners of the layer depends on the order the axes are peeled; of the d!
    orders the one whose cells are closest to square (least rounding of the counts) is used.
    """
    tiny = _TINY * scale
    best = min(
        (
            _slabs(big_lo, big_hi, small_lo, small_hi, order, tiny)
            for order in itertools.permutations(range(big_lo.size))
        ),
        key=_rounding_error,
    )
    out.extend(_slab_cells(lo, hi, a) for lo, hi, a in best)


def _side_layers(gaps: np.ndarray, law: dict) -> list[list[np.ndarray]]:
    """fit_layers for each of the [d, 2] side gaps."""
    return [[fit_layers(float(g), **law) for g in row] for row in gaps]


def _at(c: np.ndarray, k: int) -> float:
    return float(c[min(k, c.size - 1)])


def self_similar_band(R_lo, R_hi, lo, hi, dx_min: float, growth: float) -> float:
    """Default fine band outside a compact ROI: the width at which its frames become self-similar.

    A slab of the frame at distance c from a box ROI of half-size b has edge 2(b + c); with the
    layer law t_{k+1} = growth t_k, the edge-to-thickness ratio stays constant (so every frame has
    the same cell count per edge and the neighbour ratio is exactly ``growth``) when growth starts
    at b + c = (1/(growth - 1) + 1) dx_min. Returns that c (>= 0), or 0 when fewer than two axes
    are not spanned by the ROI (planes, faces: the slabs span the box and need no band).
    """
    free = ~((R_lo <= lo) & (R_hi >= hi))
    if free.sum() < 2:
        return 0.0
    b = 0.5 * float(np.min((R_hi - R_lo)[free]))
    return max(0.0, (1.0 / (growth - 1.0) + 1.0) * dx_min - b)


def _outside_cells(R_lo, R_hi, lo, hi, law, scale, out) -> None:
    gaps = np.stack([R_lo - lo, hi - R_hi], axis=1)
    cs = _side_layers(gaps, law)
    n_shell = max(c.size - 1 for row in cs for c in row)
    d = lo.size

    def box(k):
        blo = np.array([R_lo[a] - _at(cs[a][0], k) for a in range(d)])
        bhi = np.array([R_hi[a] + _at(cs[a][1], k) for a in range(d)])
        return blo, bhi

    for k in range(n_shell):
        _shell_cells(*box(k + 1), *box(k), scale, out)


def _inside_cells(R_lo, R_hi, faces, law, scale, out) -> None:
    ext = R_hi - R_lo
    both = faces[:, 0] & faces[:, 1]
    gaps = np.where(faces, np.where(both, 0.5 * ext, ext)[:, None], 0.0)
    cs = _side_layers(gaps, law)
    n_shell = max(c.size - 1 for row in cs for c in row)
    d = R_lo.size
    tiny = _TINY * scale

    def box(k):
        blo = np.array([R_lo[a] + _at(cs[a][0], k) for a in range(d)])
        bhi = np.array([R_hi[a] - _at(cs[a][1], k) for a in range(d)])
        # the last layers of the two faces of an axis meet in the middle: close the box exactly
        bhi = np.where(bhi - blo <= tiny, blo, bhi)
        return blo, bhi

    for k in range(n_shell):
        (blo, bhi), (slo, shi) = box(k), box(k + 1)
        _shell_cells(blo, bhi, slo, shi, scale, out)
        if np.any(shi - slo <= tiny):
            return


def _resolve_roi(roi: AbstractROI, lo, hi, dx_min) -> ShellSpec:
    """The ROI's spec clipped to the fill box, with faces closer than dx_min/2 to it snapped onto it."""
    if not isinstance(roi, AbstractROI):
        raise TypeError(
            f"graded_fill: roi must be a region of interest instance (Point, Plane, BoxSurface, "
            f"Sphere), got {roi!r}"
        )
    s = roi.spec(lo, hi)
    if np.any(s.lo > hi + 0.5 * dx_min) or np.any(s.hi < lo - 0.5 * dx_min):
        raise ValueError(
            f"graded_fill: roi must touch the fill box [lo, hi] = [{lo.tolist()}, "
            f"{hi.tolist()}], its box is [{s.lo.tolist()}, {s.hi.tolist()}]"
        )
    R_lo, R_hi = np.clip(s.lo, lo, hi), np.clip(s.hi, lo, hi)
    R_lo = np.where(R_lo - lo < 0.5 * dx_min, lo, R_lo)
    R_hi = np.where(hi - R_hi < 0.5 * dx_min, hi, R_hi)
    thin = R_hi - R_lo < 0.5 * dx_min
    mid = 0.5 * (R_lo + R_hi)
    R_lo, R_hi = np.where(thin, mid, R_lo), np.where(thin, mid, R_hi)
    return s._replace(lo=R_lo, hi=R_hi)


def _filled(x: np.ndarray, s: ShellSpec) -> np.ndarray:
    """Which points of a uniform lattice lie in the part of the box the ROI says to fill (ratio = 1)."""
    in_R = np.all((x > s.lo) & (x < s.hi), axis=1)
    keep = np.ones(x.shape[0], bool)
    if not s.inside:
        keep &= ~in_R
    if not s.outside:
        keep &= in_R
    return keep


def graded_fill(
    lo, hi, *, dx_min, ratio, roi: AbstractROI, growth=1.1, band=None, smooth=0.0, inside=None
) -> GradedSet:
    """Fill the box ``[lo, hi]`` with particles graded from dx_min at ``roi`` to dx_max = ratio*dx_min.

    lo, hi   corners of the fill box (2D or 3D), lo < hi on every axis.
    dx_min   spacing at the region of interest (0 < dx_min <= smallest box edge).
    ratio    stretching ratio dx_max/dx_min (>= 1). ratio = 1 returns :func:`lattice` exactly
             (points inside a solid ROI body removed, mask applied).
    roi      region of interest instance: :class:`Point`, :class:`Plane`, :class:`BoxSurface`,
             :class:`Sphere` (see ``_roi.py``).
    growth   spacing factor between neighbouring layers, 1 < growth <= 2 (1.05-1.2 typical); the
             spacing grows linearly with distance, ds/dd = growth - 1.
    band     width next to the ROI kept at dx_min (>= 0; at least one layer). None (default):
             one layer for ROIs that span all axes but one (planes, faces of the fill box) and
             for inside layers; outside a compact ROI (point, segment, small box) the width at
             which its frames become self-similar, (1/(growth - 1) + 1) dx_min minus the ROI's
             half-size (11 dx_min around a point at growth 1.1), see :func:`self_similar_band`.
             band=0 gives the fewest particles, with neighbour ratios up to ~1.16 growth in the
             first frames around a point.
    smooth   box-average the log-spacing ramp over this many layers (>= 0): rounds off the kinks
             where the growth starts and stops, which halves to thirds the peak kernel-sum density
             error next to a plane ROI (1.4 % -> 0.4 % at smooth=6, growth 1.1) for ~15 % more
             particles; the growth bound still holds.
    inside   optional predicate ``inside(position [N, d]) -> bool [N]``: cells whose centre is
             outside are dropped (the filled volume is then the union of the kept cells, within
             about one cell layer of the predicate's boundary).

    Returns ``GradedSet(position [N, d], spacing [N])``: cell centres and spacing =
    (cell volume)^(1/d), ordered layer by layer from the ROI outwards. sum(spacing**d) equals the
    filled volume to round-off (without a mask: the box volume minus a solid ROI body). Spacings
    lie in [dx_min, ratio*dx_min] up to the per-side fitting (a few per cent; up to ~1.5x for a
    gap of one or two layers, e.g. an ROI ~dx_min from the box face; faces closer than dx_min/2
    are snapped onto the box).

    Mass and h (done by callers, e.g. ``Particles.create(position, spacing=spacing, density=rho)``):
    m_i = rho_i * spacing_i**d, the seed's "mass proportional to its own area or volume", and
    h_i = 1.23 * spacing_i for the cubic spline. Here the cells partition the region, so
    spacing_i**d *is* particle i's measured volume. A Voronoi volume of the centres would differ
    by redistributing volume between neighbours of different size at the layer steps (a few per
    cent of (growth - 1)), not in total, and it costs a tessellation of 1e6 points; the cell
    volume is exact for the partition and local, so it is used.
    """
    where = "graded_fill"
    lo, hi = check_box(lo, hi, where=where)
    dx_min = check_positive(dx_min, "dx_min", where=where)
    ratio = check_ratio(ratio, where=where)
    growth = check_growth(growth, where=where)
    band, smooth = _check_band_smooth(band, smooth, where)
    if dx_min > np.min(hi - lo):
        raise ValueError(f"{where}: dx_min={dx_min} must be <= the smallest box edge {np.min(hi - lo)}")
    if inside is not None and not callable(inside):
        raise TypeError(
            f"{where}: inside must be a predicate inside(position [N, d]) -> bool [N], got {inside!r}"
        )
    spec = _resolve_roi(roi, lo, hi, dx_min)

    if ratio == 1.0:
        x = lattice(lo, hi, dx_min)
        x = x[_filled(x, spec)]
        spacing = np.full(x.shape[0], dx_min)
    else:
        law = {"dx_min": dx_min, "ratio": ratio, "growth": growth, "smooth": smooth}
        cells = _graded_cells(spec, lo, hi, law, band)
        if not cells:
            raise ValueError(
                f"{where}: the roi {roi!r} leaves nothing to fill in [{lo.tolist()}, {hi.tolist()}]"
            )
        x = np.concatenate([c[0] for c in cells])
        spacing = np.concatenate([c[1] for c in cells])
    if inside is not None:
        keep = np.asarray(inside(x), bool).reshape(-1)
        if keep.shape != (x.shape[0],):
            raise ValueError(f"{where}: inside must return one bool per particle, got shape {keep.shape}")
        x, spacing = x[keep], spacing[keep]
    return GradedSet(x, spacing)


def _check_band_smooth(band, smooth, where: str):
    """``band`` (None or a finite float >= 0) and ``smooth`` (a finite float >= 0)."""
    if band is not None:
        band = float(band)
        if not (np.isfinite(band) and band >= 0):
            raise ValueError(f"{where}: band (width kept at dx_min) must be None or >= 0, got {band!r}")
    smooth = float(smooth)
    if not (np.isfinite(smooth) and smooth >= 0):
        raise ValueError(
            f"{where}: smooth (layers the growth ramp is averaged over) must be >= 0, got {smooth!r}"
        )
    return band, smooth


def _graded_cells(spec: ShellSpec, lo, hi, law: dict, band) -> list:
    """The cells (position, spacing) of the inside and outside layers of a resolved ROI."""
    cells: list = []
    scale = float(np.max(hi - lo))
    dx_min = law["dx_min"]
    if spec.inside:
        b_in = 0.0 if band is None else band
        n_band = band_layers(b_in + spec.band_inside, dx_min)
        _inside_cells(spec.lo, spec.hi, spec.faces, dict(law, n_band=n_band), scale, cells)
    if spec.outside:
        b_out = self_similar_band(spec.lo, spec.hi, lo, hi, dx_min, law["growth"]) if band is None else band
        n_band = band_layers(b_out + spec.band_outside, dx_min)
        _outside_cells(spec.lo, spec.hi, lo, hi, dict(law, n_band=n_band), scale, cells)
    return cells
