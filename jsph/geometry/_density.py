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
        raise ValueError(
            "hydrostatic_density: particles far above free_surface_y give a negative Tait "
            f"density; highest particle at {x[:, axis].max()}, free_surface_y={free_surface_y}"
        )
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


#: reach bins grow by this factor: queries per bin use the bin's largest reach
_BIN_FACTOR = 1.25
#: pairs per jitted kernel evaluation (fixed, so the kernel compiles once per kernel/dim/mode)
_CHUNK = 1 << 18


def _pairs(x: np.ndarray, reach: np.ndarray):
    """Ordered pairs (i, j), i == j included, with |x_i - x_j| < max(reach_i, reach_j); and r_ij.

    Vectorised: particles are binned by reach (factor 1.25), each bin does one k-nearest query
    bounded by its largest reach (k doubled until no neighbour is cut off), which finds
    A = {(i, j): r_ij < reach_i}; the reverse of every pair of A with r_ij >= reach_j completes
    the symmetric set without a sort.
    """
    from scipy.spatial import cKDTree

    n = len(x)
    tree = cKDTree(x)
    logr = np.log(reach / reach.min())
    bins = np.floor(logr / np.log(_BIN_FACTOR)).astype(np.int64)
    I, J, R = [], [], []
    for b in np.unique(bins):
        idx = np.nonzero(bins == b)[0]
        bound = float(reach[idx].max())
        k = 32
        while True:
            k = min(k, n)
            d, j = tree.query(x[idx], k=k, distance_upper_bound=bound)
            if k == n or np.all(np.isinf(d[:, -1])):
                break
            k *= 2
        keep = d < reach[idx][:, None]
        I.append(np.repeat(idx, keep.sum(axis=1)))
        J.append(j[keep])
        R.append(d[keep])
    i, j, r = np.concatenate(I), np.concatenate(J), np.concatenate(R)
    back = r >= reach[j]
    return np.concatenate([i, j[back]]), np.concatenate([j, i[back]]), np.concatenate([r, r[back]])


def _kernel_fn(kernel, dim: int, h_average: str):
    import jax

    def f(r, hi, hj):
        if h_average == "mean":
            return kernel.w(r, 0.5 * (hi + hj), dim)
        return 0.5 * (kernel.w(r, hi, dim) + kernel.w(r, hj, dim))

    return jax.jit(f)


def _pair_kernel(kernel, dim, h_average, r, hi, hj) -> np.ndarray:
    """W_ij for all pairs, in fixed-size jitted chunks (float32 on the default JAX config)."""
    f = _kernel_fn(kernel, dim, h_average)
    out = np.empty(r.size)
    for a in range(0, r.size, _CHUNK):
        b = min(a + _CHUNK, r.size)
        chunk = [np.pad(v[a:b], (0, _CHUNK - (b - a)), constant_values=1.0) for v in (r, hi, hj)]
        out[a:b] = np.asarray(f(*chunk), np.float64)[: b - a]
    return out


def summation_density(position, mass, h, *, kernel=None, h_average="mean") -> np.ndarray:
    """rho_i = sum_j m_j W_ij [N], brute force over cKDTree pairs (host reference, float64 sums).

    h_average "mean": W_ij = W(r_ij, (h_i + h_j)/2) (Shi et al. 2017, eq. 1);
              "kernel": W_ij = (W(r_ij, h_i) + W(r_ij, h_j))/2 (Hernquist & Katz 1989).
    kernel: a jsph kernel instance, default ``CubicSpline()``; its ``w`` runs under jit in fixed
    chunks of pairs (float32 unless x64 is enabled: relative round-off ~1e-7, far below the
    1e-3 errors this measures). ~11 s per 1e6 particles on 2 cores.
    """
    from jsph.kernels import CubicSpline

    kernel = CubicSpline() if kernel is None else kernel
    if h_average not in ("mean", "kernel"):
        raise ValueError(f"summation_density: h_average must be 'mean' or 'kernel', got {h_average!r}")
    x = np.asarray(position, np.float64)
    n, dim = x.shape
    m = np.broadcast_to(np.asarray(mass, np.float64), (n,))
    h = np.broadcast_to(np.asarray(h, np.float64), (n,))
    i, j, r = _pairs(x, kernel.support * h)
    wij = _pair_kernel(kernel, dim, h_average, r, h[i], h[j])
    return np.bincount(i, weights=m[j] * wij, minlength=n)


def summation_density_error(
    position,
    spacing,
    *,
    lo,
    hi,
    rho_ref=1.0,
    mass=None,
    h_ratio=1.23,
    kernel=None,
    h_average="mean",
    periodic=None,
) -> DensityError:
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
        shifts = np.meshgrid(*[[-1, 0, 1] if p else [0] for p in periodic], indexing="ij")
        for shift in np.array(shifts).reshape(dim, -1).T:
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
    return DensityError(
        rho, err, interior, float(np.max(np.abs(e))), float(np.sqrt(np.mean(e**2))), float(np.mean(e))
    )
