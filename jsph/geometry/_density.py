"""Initial density: hydrostatic (no initial pressure shock) and the SPH summation-density check.

Both run on the host (NumPy + scipy's cKDTree); the kernel is a jsph kernel instance evaluated on
the pair list, so the check uses exactly the W the solver uses.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from ._checks import check_positive


def hydrostatic_density(position, *, free_surface_y, rho0, c0, gamma=7.0, g=9.81, axis=-1) -> np.ndarray:
    """Density [N] in hydrostatic balance with the Tait equation of state.

    p(y) = rho0 g (H - y) with H = ``free_surface_y`` (the vertical axis is ``axis``, default the
    last: y in 2D, z in 3D), inverted through Tait p = B ((rho/rho0)^gamma - 1), B = rho0 c0^2/gamma:

        rho(y) = rho0 (1 + gamma g (H - y) / c0^2)^(1/gamma)

    so the EOS returns exactly the hydrostatic pressure at t = 0. Masses: with
    ``Particles.create(position, spacing=dx, density=rho)`` the default mass is rho_i dx_i^d, for
    which the summation density sum_j m_j W_ij reproduces this rho(y) as well (use that with
    summation density); the seed's m_i = rho0 dx_i^d differs from it by the factor rho0/rho_i
    (about 1 % at the bottom of a tank with c0 = 10 sqrt(g H), gamma = 7), harmless with the continuity
    equation, which evolves rho itself.
    """
    x = np.asarray(position, np.float64)
    if x.ndim != 2:
        raise ValueError(f"hydrostatic_density: position must be [N, d], got shape {x.shape}")
    rho0 = check_positive(rho0, "rho0", where="hydrostatic_density")
    c0 = check_positive(c0, "c0", where="hydrostatic_density")
    gamma = check_positive(gamma, "gamma", where="hydrostatic_density")
    depth = float(free_surface_y) - x[:, axis]
    base = 1.0 + gamma * float(g) * depth / c0**2
    if np.any(base <= 0):
        raise ValueError("hydrostatic_density: particles far above free_surface_y give negative Tait density; "
                         f"highest particle at {x[:, axis].max()}, free_surface_y={free_surface_y}")
    return rho0 * base ** (1.0 / gamma)


class DensityError(NamedTuple):
    """Result of :func:`summation_density_error`.

    rho [N] the summation density; rel_error [N] = rho/rho_ref - 1; interior [N] bool, the
    particles whose whole support lies inside the box; max_abs, rms, mean: statistics of
    rel_error over the interior.
    """

    rho: np.ndarray
    rel_error: np.ndarray
    interior: np.ndarray
    max_abs: float
    rms: float
    mean: float


def _pairs(x: np.ndarray, reach: np.ndarray):
    """All ordered pairs (i, j), i == j included, with |x_i - x_j| < max(reach_i, reach_j)."""
    from scipy.spatial import cKDTree

    tree = cKDTree(x)
    lists = tree.query_ball_point(x, reach, return_sorted=False)
    counts = np.fromiter((len(v) for v in lists), np.int64, len(lists))
    i = np.repeat(np.arange(len(x)), counts)
    j = np.fromiter((k for v in lists for k in v), np.int64, int(counts.sum()))
    # a pair is found from the member with the larger reach; add the reverse direction, dedupe
    key = np.unique(np.concatenate([i * len(x) + j, j * len(x) + i]))
    return key // len(x), key % len(x)


def summation_density(position, mass, h, *, kernel=None, h_average="mean") -> np.ndarray:
    """rho_i = sum_j m_j W_ij [N], brute force over cKDTree pairs (host reference, float64 sums).

    h_average "mean": W_ij = W(r_ij, (h_i + h_j)/2) (Shi et al. 2017, eq. 1);
              "kernel": W_ij = (W(r_ij, h_i) + W(r_ij, h_j))/2 (Hernquist & Katz 1989).
    kernel: a jsph kernel instance, default ``CubicSpline()``.
    """
    from jsph.kernels import CubicSpline

    kernel = CubicSpline() if kernel is None else kernel
    if h_average not in ("mean", "kernel"):
        raise ValueError(f"summation_density: h_average must be 'mean' or 'kernel', got {h_average!r}")
    x = np.asarray(position, np.float64)
    n, dim = x.shape
    m = np.broadcast_to(np.asarray(mass, np.float64), (n,))
    h = np.broadcast_to(np.asarray(h, np.float64), (n,))
    i, j = _pairs(x, kernel.support * h)
    r = np.linalg.norm(x[i] - x[j], axis=1)

    def w(hh):
        return np.asarray(kernel.w(r, hh, dim), np.float64)

    wij = w(0.5 * (h[i] + h[j])) if h_average == "mean" else 0.5 * (w(h[i]) + w(h[j]))
    return np.bincount(i, weights=m[j] * wij, minlength=n)


def summation_density_error(position, spacing, *, lo, hi, rho_ref=1.0, mass=None, h_ratio=1.23, kernel=None,
                            h_average="mean", periodic=None) -> DensityError:
    """Initial SPH density error of a particle set: sum_j m_j W(r_ij, h_ij) against ``rho_ref``.

    position [N, d], spacing [N] (e.g. from :func:`graded_fill`); lo, hi the fill box. mass
    defaults to rho_ref * spacing^d (``rho_ref`` scalar or [N], e.g. :func:`hydrostatic_density`),
    h = h_ratio * spacing (1.23 for the cubic spline, Shi et al. 2017). Interior particles: those
    farther than kappa * 1.5 h_i from every face of the box (kappa = kernel support; the 1.5 covers
    the larger h of coarser neighbours), so the truncated support at a free surface or wall is not
    counted as an error. ``periodic`` (d bools) wraps those axes instead (Taylor-Green box).
    """
    x = np.asarray(position, np.float64)
    n, dim = x.shape
    s = np.broadcast_to(np.asarray(spacing, np.float64), (n,))
    lo = np.asarray(lo, np.float64)
    hi = np.asarray(hi, np.float64)
    check_positive(h_ratio, "h_ratio", where="summation_density_error")
    from jsph.kernels import CubicSpline

    kernel = CubicSpline() if kernel is None else kernel
    rho_ref = np.broadcast_to(np.asarray(rho_ref, np.float64), (n,))
    m = rho_ref * s**dim if mass is None else np.broadcast_to(np.asarray(mass, np.float64), (n,))
    h = h_ratio * s
    periodic = np.zeros(dim, bool) if periodic is None else np.asarray(periodic, bool)
    margin = kernel.support * 1.5 * h
    gap = np.minimum(x - lo, hi - x)
    interior = np.all(periodic | (gap >= margin[:, None]), axis=1)
    if periodic.any():
        # images of the particles within reach of a periodic face (shifts of +-L on those axes)
        L = hi - lo
        reach = float(kernel.support * h.max())
        xs, idx = [x], [np.arange(n)]
        for shift in np.array(np.meshgrid(*[[-1, 0, 1] if p else [0] for p in periodic], indexing="ij")).reshape(
                dim, -1).T:
            if not shift.any():
                continue
            y = x + shift * L
            near = np.all((y > lo - reach) & (y < hi + reach), axis=1)
            xs.append(y[near])
            idx.append(np.nonzero(near)[0])
        idx = np.concatenate(idx)
        rho = summation_density(np.concatenate(xs), m[idx], h[idx], kernel=kernel, h_average=h_average)[:n]
    else:
        rho = summation_density(x, m, h, kernel=kernel, h_average=h_average)
    err = rho / rho_ref - 1.0
    e = err[interior]
    if e.size == 0:
        raise ValueError("summation_density_error: no interior particles (box smaller than ~6 h)")
    return DensityError(rho, err, interior, float(np.max(np.abs(e))), float(np.sqrt(np.mean(e**2))),
                        float(np.mean(e)))
