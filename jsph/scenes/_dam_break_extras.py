"""The dam break's optional obstacle and wet bed: option parsing, geometry checks, the bore diagnostic.

Host side, NumPy only (the options are checked before the solver loads). Lengths in the options are in
units of the column width a; the functions here return metres, snapped to the particle grid of
spacing dx (the column's lattice: cell faces at multiples of dx from the tank's corner), so that the
fluid next to an obstacle or on the bed stands one dx from the wall particles, as at the tank walls.
"""

from __future__ import annotations

import math

import numpy as np

from ..checks import ValidationError
from ._stoker import reflection_catches_bore, stoker

#: the bore front is where the depth is this fraction of the way from the bed d up to Stoker's h_m
BORE_LEVEL = 0.5
#: bins of the depth profile, in particle spacings (a bin of a bed d = 4 dx deep holds 16 particles)
BORE_BIN = 4
#: the bore is resolved (``validate`` compares it with Stoker) when h_m - d is at least this many dx
BORE_MIN_HEIGHT = 2.0


def parse_box(text: str):
    """'x0,y0,x1,y1' -> (x0, y0, x1, y1) of finite floats with x0 < x1 and y0 < y1; '' -> None;
    anything else -> ValueError (the Option check turns it into the one-line message)."""
    if not text.strip():
        return None
    parts = text.split(",")
    if len(parts) != 4:
        raise ValueError(text)
    x0, y0, x1, y1 = (float(p) for p in parts)
    if not all(math.isfinite(v) for v in (x0, y0, x1, y1)) or not (x0 < x1 and y0 < y1):
        raise ValueError(text)
    return x0, y0, x1, y1




def obstacle_box(opts: dict, a: float, dx: float, L: float, H: float):
    """The obstacle [lo, hi] in metres from ``opts["obstacle"]`` (units of a), corners snapped to
    multiples of dx, or None. Refused (ValidationError, one line) unless it lies inside the tank
    [0, L] x [0, tank_height H], clear of the column [0, a] x [0, H], and every edge holds >= 2 particles."""
    box = parse_box(opts["obstacle"])
    if box is None:
        return None
    text = opts["obstacle"]
    x0, y0, x1, y1 = box
    ht = opts["tank_height"] * H / a
    la, lh = L / a, H / a
    tol = 1e-9
    if x0 < -tol or y0 < -tol or x1 > la + tol or y1 > ht + tol:
        raise ValidationError(f"obstacle: {text!r} is not inside the tank; valid: 0 <= x0 < x1 <= "
                              f"{la:.6g} (tank_length), 0 <= y0 < y1 <= {ht:.6g} (tank_height * height), units of a")
    if x0 < 1.0 - tol and y0 < lh - tol:
        raise ValidationError(f"obstacle: {text!r} overlaps the water column [0, 1] x [0, {lh:g}]; valid: "
                              f"x0 >= 1 or y0 >= {lh:g} (height), units of a")
    lo = np.round(np.array([x0, y0]) * a / dx) * dx
    hi = np.round(np.array([x1, y1]) * a / dx) * dx
    if np.any(hi - lo < 2 * dx * (1 - 1e-9)):
        raise ValidationError(f"obstacle: {text!r} is {float(np.min(hi - lo)) / dx:.3g} particles across at "
                              f"dx = {dx / a:.4g} a; valid: every edge >= 2 dx = {2 * dx / a:.4g} a")
    return lo, hi


def bed_depth(opts: dict, a: float, dx: float, H: float) -> float:
    """The wet bed's depth d in metres (``opts["wet_bed"]`` * a as whole rows of dx; 0: dry bed).
    Refused unless 2 dx <= d < H (ValidationError, one line)."""
    if opts["wet_bed"] == 0:
        return 0.0
    rows = round(opts["wet_bed"] * a / dx)
    d = rows * dx
    if rows < 2 or d >= H * (1 - 1e-9):
        raise ValidationError(f"wet_bed: {opts['wet_bed']!r} is {opts['wet_bed'] * a / dx:.3g} rows of particles "
                              f"at dx = {dx / a:.4g} a; valid: 2 dx = {2 * dx / a:.4g} <= wet_bed < height = "
                              f"{H / a:g} (units of a)")
    return d


def check_graded(opts: dict):
    """The graded model's region of interest is the dry-bed surge (the column's faces and the floor):
    an obstacle or a bed would be coarse where the flow hits them; refused rather than guessed."""
    if opts["graded"] > 1.0 and (opts["obstacle"] or opts["wet_bed"] > 0):
        which = "obstacle" if opts["obstacle"] else "wet_bed"
        raise ValidationError(f"graded: {opts['graded']!r} is out of range with {which} set; valid: graded = 1 "
                              "(the graded dam break refines the dry-bed surge front only)")


def depth_profile(x, volume, *, L: float, dx: float):
    """(bin centres [B], depth [B]) over [0, L]: the fluid volume (m / rho) per bin of BORE_BIN dx
    (the last bin what is left of L), divided by the bin's width: the shallow-water depth, blind to
    air pockets and to single drops thrown ahead. The bins are whole numbers of dx from x = 0, as
    the lattice is, so a bin of still water holds whole columns of particles. x [N, 2], volume [N]."""
    w = BORE_BIN * dx
    nb = max(1, math.ceil(L / w - 1e-6))
    edges = np.minimum(np.arange(nb + 1) * w, L)
    vol = np.histogram(np.asarray(x)[:, 0], bins=edges, weights=np.asarray(volume, np.float64))[0]
    return 0.5 * (edges[1:] + edges[:-1]), vol / np.diff(edges)


def bore_front(x, volume, *, L: float, dx: float, level: float) -> float:
    """Bore front [m]: the foremost x where the depth (``depth_profile``) exceeds ``level``, interpolated
    linearly between the centres of the last bin above ``level`` and the next one. NaN if none is."""
    c, depth = depth_profile(x, volume, L=L, dx=dx)
    above = np.nonzero(depth > level)[0]
    if not len(above):
        return float("nan")
    k = int(above[-1])
    if k == len(c) - 1:
        return float(L)
    return float(c[k] + (c[k + 1] - c[k]) * (depth[k] - level) / (depth[k] - depth[k + 1]))


def bore_level(d: float, H: float) -> float:
    """The depth at which the bore is taken: d + BORE_LEVEL (h_m - d), h_m Stoker's bore depth."""
    return d + BORE_LEVEL * (stoker(d / H).depth * H - d)


def bore_resolved(d: float, H: float, dx: float) -> bool:
    """Stoker's bore is at least BORE_MIN_HEIGHT dx high (the level then stands >= 1 dx above the bed,
    above the bins' particle noise); a lower one the diagnostic cannot follow."""
    return stoker(d / H).depth * H - d >= BORE_MIN_HEIGHT * dx


def stoker_window(d: float, H: float, a: float, L: float, *, t_from: float = 4.0, margin: float = 2.0):
    """The times (t sqrt(g / H)) where the SPH bore is compared with Stoker: from ``t_from`` (after the
    collapse of the column has become a shallow-water flow) to the first of the reflected rarefaction
    overtaking the bore and the bore coming within ``margin`` H of the far wall (Stoker's bore speed)."""
    s = stoker(d / H)
    t_wall = (L - a - margin * H) / H / s.bore_speed
    return t_from, min(reflection_catches_bore(d / H, a / H), t_wall)


def bore_speed_error(t, x_b, *, a: float, H: float, d: float, L: float, g: float, t_from: float = 4.0) -> dict:
    """SPH bore against Stoker inside ``stoker_window``: the least-squares speed of x_b(t) there over
    Stoker's U (``bore_speed_rel_error``, signed, > 0: SPH faster) and the mean of (x_b - x_Stoker) / H
    (``bore_offset_over_H``: the lead the transient left). t [s], x_b [m] per frame."""
    t_s = np.asarray(t, np.float64) * math.sqrt(g / H)
    x = (np.asarray(x_b, np.float64) - a) / H
    t0, t1 = stoker_window(d, H, a, L, t_from=t_from)
    sel = (t_s >= t0) & (t_s <= t1) & np.isfinite(x)
    U = stoker(d / H).bore_speed
    if sel.sum() < 3:
        return {"bore_speed_rel_error": float("nan"), "bore_offset_over_H": float("nan"), "stoker_speed": U,
                "t_from": t0, "t_to": t1, "n_frames": int(sel.sum())}
    slope = float(np.polyfit(t_s[sel], x[sel], 1)[0])
    return {"bore_speed_rel_error": slope / U - 1.0, "bore_offset_over_H": float(np.mean(x[sel] - U * t_s[sel])),
            "stoker_speed": U, "sph_speed": slope, "t_from": t0, "t_to": t1, "n_frames": int(sel.sum())}


def penetrated(x, lo, hi, dx: float) -> int:
    """Fluid particles more than dx / 2 inside the obstacle box [lo, hi] (x [N, 2])."""
    x = np.asarray(x, np.float64)
    inside = np.min(np.minimum(x - lo, hi - x), axis=1)
    return int(np.sum(inside > 0.5 * dx))
