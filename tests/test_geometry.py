"""Particle generators in jsph.geometry: tiling, separation, grading, seed models, density init."""

import numpy as np
import pytest

from jsph import geometry as geo


# ---------------------------------------------------------------- seed NNPS models (Shi et al. 2017)
@pytest.mark.parametrize("model", [1, 2])
def test_seed_models_size_and_dx_range(model):
    ratio, dx_min = geo.SEED_MODELS[model]
    pos, dx = geo.seed_nnps_model(ratio)
    assert pos.shape == (300 * 300, 2) and dx.shape == (300 * 300,)
    np.testing.assert_allclose([dx.min(), dx.max()], [dx_min, ratio * dx_min], rtol=1e-12)
    # cells tile the box [0, L]^2 exactly
    L = pos.max(axis=0) + 0.5 * ratio * dx_min
    np.testing.assert_allclose(np.sum(dx**2), np.prod(L), rtol=1e-12)


def test_seed_model_3d_and_explicit_dx_min():
    pos, dx = geo.seed_nnps_model(5.0, n_side=20, dx_min=0.01, dim=3)
    assert pos.shape == (8000, 3)
    np.testing.assert_allclose([dx.min(), dx.max()], [0.01, 0.05], rtol=1e-12)
    w = geo._seed_models.graded_widths(20, 0.01, 5.0)
    np.testing.assert_allclose(np.sum(dx**3), w.sum() ** 3, rtol=1e-12)
    assert np.all(np.diff(np.unique(pos[:, 0])) > 0)


def test_seed_model_ratio_one_is_uniform_lattice():
    pos, dx = geo.seed_nnps_model(1.0, n_side=10, dx_min=0.1)
    np.testing.assert_allclose(pos, geo.lattice([0, 0], [1, 1], 0.1), atol=1e-12)
    np.testing.assert_allclose(dx, 0.1)


# ---------------------------------------------------------------- helpers
def _neighbour_ratios(x, s, reach=0.75):
    """Spacing ratio max/min over all pairs closer than reach*(s_i + s_j) (touching cells)."""
    from scipy.spatial import cKDTree

    p = cKDTree(x).query_pairs(2 * reach * s.max(), output_type="ndarray")
    r = np.linalg.norm(x[p[:, 0]] - x[p[:, 1]], axis=1)
    p = p[r < reach * (s[p[:, 0]] + s[p[:, 1]])]
    a, b = s[p[:, 0]], s[p[:, 1]]
    return np.maximum(a / b, b / a)


def _min_separation(x, s):
    """min over particles of (nearest-neighbour distance) / min(own spacing, neighbour's spacing)."""
    from scipy.spatial import cKDTree

    d, i = cKDTree(x).query(x, k=2)
    return float(np.min(d[:, 1] / np.minimum(s, s[i[:, 1]])))


BOX2 = ([0.0, 0.0], [1.0, 2.0])
BOX3 = ([0.0, 0.0, 0.0], [1.0, 0.6, 0.8])
# (name, box, roi, volume fraction left after a solid ROI body)
CASES = [
    ("column_free_surface", BOX2, geo.BoxSurface(faces=("+x", "+y")), 1.0),
    ("point_corner", BOX2, geo.Point((1.0, 0.0)), 1.0),
    ("point_off_centre", BOX2, geo.Point((0.37, 0.81)), 1.0),
    ("plane", BOX2, geo.Plane(1, 1.3), 1.0),
    ("bubble", BOX2, geo.Sphere((0.5, 1.0), 0.2), 1.0),
    ("body", BOX2, geo.BoxSurface((0.3, 0.4), (0.6, 0.9), fill="outside"), 1.0 - 0.15 / 2.0),
    ("column_3d", BOX3, geo.BoxSurface(faces=("+x", "+z")), 1.0),
    ("point_3d", BOX3, geo.Point((0.3, 0.2, 0.4)), 1.0),
    ("sphere_3d", ([0.0, 0.0, 0.0], [1.0, 1.0, 1.0]), geo.Sphere((0.5, 0.5, 0.5), 0.2), 1.0),
]
IDS = [c[0] for c in CASES]


def _fill(case, ratio, growth=1.1, **kw):
    _, (lo, hi), roi, _ = case
    dx_min = 0.01 if len(lo) == 2 else 0.02
    return geo.graded_fill(lo, hi, dx_min=dx_min, ratio=ratio, roi=roi, growth=growth, **kw), dx_min


# ---------------------------------------------------------------- lattice
def test_lattice_cell_centred_2d_3d():
    x = geo.lattice([0, 0], [1, 0.5], 0.1)
    assert x.shape == (50, 2)
    np.testing.assert_allclose(x[0], [0.05, 0.05])
    np.testing.assert_allclose(x[-1], [0.95, 0.45])
    x3 = geo.lattice([0, 0, -1], [0.3, 0.2, 0], 0.1)
    assert x3.shape == (3 * 2 * 10, 3)
    # L/dx an integer only up to round-off still counts fully; a remainder is left empty at hi
    assert geo.lattice([0, 0], [0.3, 0.3], 0.1).shape == (9, 2)
    assert geo.lattice([0, 0], [0.35, 0.3], 0.1).shape == (9, 2)


# ---------------------------------------------------------------- graded fill: invariants
@pytest.mark.parametrize("ratio", [2.0, 5.0, 10.0])
@pytest.mark.parametrize("case", CASES, ids=IDS)
def test_graded_tiles_region_exactly(case, ratio):
    (x, s), _ = _fill(case, ratio)
    _, (lo, hi), _, frac = case
    d = len(lo)
    volume = np.prod(np.subtract(hi, lo)) * frac
    np.testing.assert_allclose(np.sum(s**d), volume, rtol=1e-12)
    assert np.all((x > np.array(lo)) & (x < np.array(hi)))


@pytest.mark.parametrize("ratio", [2.0, 10.0])
@pytest.mark.parametrize("case", CASES, ids=IDS)
def test_graded_min_separation(case, ratio):
    (x, s), _ = _fill(case, ratio)
    assert _min_separation(x, s) > 0.85  # spec: > 0.5


@pytest.mark.parametrize("growth", [1.05, 1.1, 1.2])
@pytest.mark.parametrize("case", CASES, ids=IDS)
def test_graded_growth_bounded(case, growth):
    (x, s), dx_min = _fill(case, 5.0, growth=growth)
    q = _neighbour_ratios(x, s)
    # adjacent layers differ by exactly `growth`; rounding cell counts of short slabs (first frames
    # around a point, ends of a side) adds at most ~12 % on a few particles
    assert np.quantile(q, 0.99) <= growth * 1.06
    assert q.max() <= growth * 1.15
    assert s.min() >= 0.9 * dx_min and s.max() <= 1.1 * 5.0 * dx_min


@pytest.mark.parametrize("p", [(0.5, 1.0), (1.0, 0.0)])
@pytest.mark.parametrize("m", [5, 10])
def test_graded_point_frames_self_similar(p, m):
    """growth = 1 + 1/m and a band of (m + 1) dx_min: every cell square, neighbour ratio exactly growth."""
    growth = 1.0 + 1.0 / m
    x, s = geo.graded_fill(
        *BOX2, dx_min=0.01, ratio=4.0, roi=geo.Point(p), growth=growth, band=(m + 1) * 0.01
    )
    assert _neighbour_ratios(x, s).max() <= growth * (1 + 1e-6)


def test_graded_smooth_keeps_bounds_and_tiling():
    for smooth in (3.0, 6.0):
        x, s = geo.graded_fill(
            *BOX2, dx_min=0.01, ratio=5.0, roi=geo.Plane(1, 1.0), growth=1.1, smooth=smooth
        )
        np.testing.assert_allclose(np.sum(s**2), 2.0, rtol=1e-12)
        assert _neighbour_ratios(x, s).max() <= 1.1 * 1.01


@pytest.mark.parametrize("case", CASES, ids=IDS)
def test_graded_spacing_monotone_with_distance(case):
    (x, s), dx_min = _fill(case, 5.0)
    _, (lo, hi), roi, _ = case
    d = roi.distance(x, lo, hi)
    order = np.argsort(d, kind="stable")
    d_sorted, s_sorted = d[order], s[order]
    # particles two of their own layers (or more) farther from the ROI are at least as coarse, up
    # to the per-side fit of whole layers into short gaps (~8 % for a 9-layer side) and the
    # rounding of cell counts in short slabs; the one-layer slack absorbs the offset between the
    # inside and outside layer families of a sphere (its inner band is whole layers)
    suffix_min = np.minimum.accumulate(s_sorted[::-1])[::-1]
    j = np.searchsorted(d_sorted, d_sorted + 2 * s_sorted)
    ok = j < len(d)
    assert np.all(s_sorted[ok] <= suffix_min[j[ok]] * 1.15)
    # fine at the ROI, coarse far away (dx_max where the box is deep enough: 2D)
    assert np.all(s[d < 0.5 * dx_min] < 1.1 * dx_min)
    assert np.median(s[d > np.quantile(d, 0.95)]) > 2 * dx_min
    if len(lo) == 2:
        assert s.max() > 0.95 * 5.0 * dx_min


@pytest.mark.parametrize("case", CASES, ids=IDS)
def test_graded_ratio_one_is_lattice(case):
    (x, s), dx_min = _fill(case, 1.0)
    _, (lo, hi), _, frac = case
    ref = geo.lattice(lo, hi, dx_min)
    if frac == 1.0:
        np.testing.assert_array_equal(x, ref)
    else:  # the solid body's lattice points are removed
        assert set(map(tuple, x)) <= set(map(tuple, ref)) and len(x) < len(ref)
    np.testing.assert_array_equal(s, dx_min)


def test_graded_fewer_particles_and_deterministic():
    lo, hi = BOX2
    roi = geo.BoxSurface(faces=("+x", "+y"))
    n = [geo.graded_fill(lo, hi, dx_min=0.01, ratio=r, roi=roi).n for r in (1.0, 2.0, 5.0, 10.0)]
    assert n[0] == 20000 and n[0] > n[1] > n[2] > n[3]
    a = geo.graded_fill(lo, hi, dx_min=0.01, ratio=5.0, roi=roi)
    b = geo.graded_fill(lo, hi, dx_min=0.01, ratio=5.0, roi=roi)
    np.testing.assert_array_equal(a.position, b.position)


def test_graded_mask_predicate():
    r = 0.4

    def disc(x):
        return np.sum((x - [0.5, 0.5]) ** 2, axis=1) < r**2

    x, s = geo.graded_fill([0, 0], [1, 1], dx_min=0.005, ratio=4.0, roi=geo.Point((0.5, 0.9)), inside=disc)
    assert np.all(disc(x))
    # whole cells are kept by their centre: the volume matches the disc to about a cell layer
    assert abs(np.sum(s**2) / (np.pi * r**2) - 1) < 0.01


def test_graded_into_particles():
    from jsph.state import Particles

    x, s = geo.graded_fill(*BOX2, dx_min=0.02, ratio=3.0, roi=geo.Plane(1, 2.0))
    p = Particles.create(x, spacing=s, density=1000.0, dtype=np.float64)
    np.testing.assert_allclose(np.asarray(p.mass).sum(), 1000.0 * 2.0, rtol=1e-12)
    np.testing.assert_allclose(np.asarray(p.h), 1.23 * s)


# ---------------------------------------------------------------- bad input
@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"dx_min": 0.0}, "dx_min"),
        ({"dx_min": -0.1}, "dx_min"),
        ({"dx_min": 5.0}, "dx_min"),
        ({"ratio": 0.5}, "ratio"),
        ({"growth": 1.0}, "growth"),
        ({"growth": 0.9}, "growth"),
        ({"band": -1.0}, "band"),
        ({"smooth": -1.0}, "smooth"),
        ({"lo": [0, 0], "hi": [1, 0]}, "lo < hi"),
        ({"lo": [0, 0], "hi": [1, 1, 1]}, "same length"),
        ({"roi": "point"}, "roi"),
        ({"roi": geo.BoxSurface(faces=("+w",))}, "faces"),
        ({"roi": geo.BoxSurface(faces=("+x",), fill="both")}, "fill='inside'"),
        ({"roi": geo.Point((5.0, 5.0))}, "touch"),
        ({"roi": geo.Plane(2, 0.5)}, "axis"),
        ({"inside": 3}, "inside"),
    ],
)
def test_graded_bad_input(kwargs, match):
    args = {"lo": [0, 0], "hi": [1, 1], "dx_min": 0.1, "ratio": 2.0, "roi": geo.Point((0.5, 0.5))}
    args.update(kwargs)
    error = TypeError if match in ("roi", "inside") else ValueError  # wrong type, not a bad value
    with pytest.raises(error, match=match):
        geo.graded_fill(args.pop("lo"), args.pop("hi"), **args)


@pytest.mark.parametrize(
    "call, match",
    [
        (lambda: geo.lattice([0, 0], [1, 1], 0.0), "dx"),
        (lambda: geo.lattice([1, 0], [0, 1], 0.1), "lo < hi"),
        (lambda: geo.seed_nnps_model(0.5), "ratio"),
        (lambda: geo.seed_nnps_model(5.0, n_side=0), "n_side"),
        (lambda: geo.seed_nnps_model(5.0, dx_min=-1.0), "dx_min"),
        (lambda: geo.seed_nnps_model(5.0, dim=4), "dim"),
    ],
)
def test_other_bad_input(call, match):
    with pytest.raises(ValueError, match=match):
        call()


# ---------------------------------------------------------------- initial density
def test_hydrostatic_density_inverts_tait():
    rho0, c0, gamma, g, H = 1000.0, 20.0, 7.0, 9.81, 0.6
    x = geo.lattice([0, 0], [0.3, H], 0.05)
    rho = geo.hydrostatic_density(x, free_surface_y=H, rho0=rho0, c0=c0, gamma=gamma, g=g)
    p = rho0 * c0**2 / gamma * ((rho / rho0) ** gamma - 1)
    np.testing.assert_allclose(p, rho0 * g * (H - x[:, 1]), rtol=1e-10)
    with pytest.raises(ValueError, match="c0"):
        geo.hydrostatic_density(x, free_surface_y=H, rho0=rho0, c0=0.0)


@pytest.mark.parametrize("dim", [2, 3])
def test_summation_density_lattice_small(dim):
    lo, hi = ([0.0] * dim, [1.0] * dim)
    dx = 0.02 if dim == 2 else 0.1
    x = geo.lattice(lo, hi, dx)
    e = geo.summation_density_error(x, dx, lo=lo, hi=hi)
    assert e.interior.sum() > 0 and e.max_abs < 2e-3  # measured 5.3e-4 (2D), 6.1e-4 (3D)
    ep = geo.summation_density_error(x, dx, lo=lo, hi=hi, periodic=[True] * dim)
    assert ep.interior.all()
    np.testing.assert_allclose(ep.max_abs, e.max_abs, rtol=1e-6)


def test_summation_density_brute_force_and_hydrostatic_masses():
    x, s = geo.graded_fill([0, 0], [0.4, 0.4], dx_min=0.02, ratio=3.0, roi=geo.Point((0.2, 0.2)))
    h = 1.23 * s
    m = s**2
    rho = geo.summation_density(x, m, h)
    # O(N^2) reference with the same kernel
    from jsph.kernels import CubicSpline

    r = np.linalg.norm(x[:, None] - x[None], axis=-1)
    w = np.asarray(CubicSpline().w(r, 0.5 * (h[:, None] + h[None]), 2), np.float64)
    np.testing.assert_allclose(rho, w @ m, rtol=1e-5)
    # hydrostatic masses m = rho(y) V: the summation density reproduces rho(y) in the interior
    xl = geo.lattice([0, 0], [1, 1], 0.02)
    rho_h = geo.hydrostatic_density(xl, free_surface_y=1.0, rho0=1000.0, c0=10 * np.sqrt(9.81))
    e = geo.summation_density_error(xl, 0.02, lo=[0, 0], hi=[1, 1], rho_ref=rho_h)
    assert e.max_abs < 2e-3


@pytest.mark.parametrize("ratio", [2.0, 5.0, 10.0])
def test_summation_density_graded_column(ratio):
    """Initial density error of the dam-break-like graded column (numbers quoted in the closing note)."""
    lo, hi = BOX2
    x, s = geo.graded_fill(lo, hi, dx_min=0.01, ratio=ratio, roi=geo.BoxSurface(faces=("+x", "+y")))
    e = geo.summation_density_error(x, s, lo=lo, hi=hi)
    assert e.rms < 5e-3 and e.max_abs < 3e-2


# ---------------------------------------------------------------- spacing field and graded segments (walls)
def test_graded_spacing_law():
    """The continuous law through the layer centres: dx_min at the ROI, slope ~(growth - 1), capped."""
    roi = geo.BoxSurface(lo=(0.0, 0.0), hi=(1.0, 0.0), fill="outside")  # a segment on the floor
    y = np.linspace(0.0, 1.0, 201)
    x = np.stack([np.full_like(y, 0.5), y], axis=1)
    s = geo.graded_spacing(x, roi, dx_min=0.01, ratio=4.0, growth=1.2)
    assert s[0] == 0.01 and s.max() == pytest.approx(0.04) and np.all(np.diff(s) >= 0)
    # it passes through the centres of the fill's layers for a face ROI (the fill fits whole
    # layers into the gap, so within a few per cent)
    g = geo.graded_fill([0.0, 0.0], [0.3, 0.6], dx_min=0.01, ratio=4.0, growth=1.2, roi=geo.BoxSurface(faces=("-y",)))
    law = geo.graded_spacing(g.position, geo.BoxSurface(faces=("-y",)), dx_min=0.01, ratio=4.0, growth=1.2,
                             lo=[0.0, 0.0], hi=[0.3, 0.6])
    np.testing.assert_allclose(g.spacing, law, rtol=0.06)


@pytest.mark.parametrize("growth", [1.1, 1.3])
def test_graded_edges_tile_and_follow_spacing(growth):
    dx = 0.01
    roi = geo.BoxSurface(lo=(0.2, 0.0), hi=(0.4, 0.0), fill="outside")

    def spacing(u):
        return geo.graded_spacing(np.stack([u, np.zeros_like(u)], 1), roi, dx_min=dx, ratio=5.0, growth=growth)

    e = geo.graded_edges(0.0, 1.3, spacing, dx_min=dx)
    w = np.diff(e)
    assert e[0] == 0.0 and e[-1] == 1.3 and np.all(w > 0)
    np.testing.assert_allclose(w, spacing(0.5 * (e[1:] + e[:-1])), rtol=0.5 * (growth - 1) + 0.02)
    ratio = np.maximum(w[1:] / w[:-1], w[:-1] / w[1:])
    assert ratio.max() <= growth * 1.01
    # a constant spacing that divides the segment gives the uniform cells exactly
    np.testing.assert_allclose(geo.graded_edges(0.0, 1.0, lambda u: np.full_like(u, 0.1), dx_min=0.1),
                               np.linspace(0.0, 1.0, 11), atol=1e-12)


def test_graded_edges_bad_input():
    with pytest.raises(ValueError, match="a < b"):
        geo.graded_edges(1.0, 1.0, lambda u: np.ones_like(u), dx_min=0.1)
    with pytest.raises(ValueError, match="spacing"):
        geo.graded_edges(0.0, 1.0, lambda u: np.zeros_like(u), dx_min=0.1)


def test_graded_reach_reports_short_and_full_fills():
    """graded_reach: a region far larger than the growth distance reaches the ratio (not short); one
    smaller than it reaches exactly the fill's largest spacing, is short, and names the distances."""
    from jsph.geometry import BoxSurface, distance_to_reach, graded_fill, graded_reach

    dx, R, g = 0.01, 3.0, 1.2
    roi = BoxSurface(faces=("-x",), fill="inside")
    need = distance_to_reach(R, g, dx)
    big = graded_fill([0, 0], [3 * need, 0.2], dx_min=dx, ratio=R, growth=g, roi=roi)
    r = graded_reach(big, dx_min=dx, ratio=R, growth=g, roi=roi, lo=[0, 0], hi=[3 * need, 0.2])
    assert not r.short and r.reached == pytest.approx(R, rel=0.05)
    small = graded_fill([0, 0], [0.5 * need, 0.2], dx_min=dx, ratio=R, growth=g, roi=roi)
    r = graded_reach(small, dx_min=dx, ratio=R, growth=g, roi=roi, lo=[0, 0], hi=[0.5 * need, 0.2])
    assert r.short and r.reached == pytest.approx(small.spacing.max() / dx)
    # available = farthest cell centre + half its spacing; spacing = sqrt(cell area), not the cell's
    # thickness, so within the cells' aspect (a few per cent of one cell, < 1 % of the gap)
    assert r.available == pytest.approx(0.5 * need, rel=0.01) and r.needed == pytest.approx(need)
    assert "reaches only" in r.message() and "\n" not in r.message()
