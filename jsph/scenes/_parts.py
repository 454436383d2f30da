"""The pieces a scene is built from: materials, fluid regions, a tank, obstacles (host side, NumPy).

Each piece turns into particles when it is added to a :class:`jsph.scenes.SceneBuilder`; the
builder then orders them [fluid regions | tank walls | obstacles] (``Particles.kind`` FLUID, WALL).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from ..geometry import (
    BoxSurface,
    GradedSet,
    graded_fill,
    graded_spacing,
    hydrostatic_density,
    lattice,
)
from ._walls import continued_tank_walls, graded_tank_walls, tank_walls


def _finite(name: str, value, ok, valid: str) -> float:
    v = float(value)
    if not (math.isfinite(v) and ok(v)):
        raise ValueError(f"{name}: {value!r} is out of range; valid: {valid}")
    return v


@dataclasses.dataclass(frozen=True)
class Material:
    """One fluid's constants (Tait equation of state, Monaghan 1994):
    p = rho0 c0^2 / gamma ((rho / rho0)^gamma - 1) + background_pressure.

    rho0 [kg/m^3] reference density (> 0); c0 [m/s] reference sound speed (> 0; ~10x the largest
    expected speed keeps density variations ~1 %); gamma Tait exponent (>= 1; 7 for water);
    nu [m^2/s] kinematic viscosity of the laminar term (Morris et al. 1997; >= 0, the dynamic
    viscosity rho0 nu goes into ``Params.viscosity``); background_pressure added to the EOS (any finite value:
    a negative one moves the pressure's zero into the fluid, as the bubble scenes' ``datum="bubble"``; the
    fluid is then in tension where p < 0, which needs particle shifting to stay regular).
    """

    rho0: float = 1000.0
    c0: float = 10.0
    gamma: float = 7.0
    nu: float = 0.0
    background_pressure: float = 0.0

    def __post_init__(self):
        _finite("material rho0", self.rho0, lambda v: v > 0, "rho0 > 0")
        _finite("material c0", self.c0, lambda v: v > 0, "c0 > 0")
        _finite("material gamma", self.gamma, lambda v: v >= 1, "gamma >= 1")
        _finite("material nu", self.nu, lambda v: v >= 0, "nu >= 0")
        _finite("material background_pressure", self.background_pressure, lambda v: True,
                "a finite number [Pa]")


def check_corners(name: str, lo, hi, dim: int) -> tuple[np.ndarray, np.ndarray]:
    """``lo``, ``hi`` as float64 [dim] with lo < hi, finite (ValueError naming ``name``)."""
    try:
        lo = np.asarray(lo, np.float64).reshape(-1)
        hi = np.asarray(hi, np.float64).reshape(-1)
    except (TypeError, ValueError):
        raise ValueError(f"{name}: lo and hi must be sequences of {dim} numbers, got {lo!r}, {hi!r}") from None
    if lo.shape != (dim,) or hi.shape != (dim,):
        raise ValueError(f"{name}: lo and hi must have {dim} components (the scene is {dim}D), "
                         f"got lo={lo.tolist()}, hi={hi.tolist()}")
    if not (np.all(np.isfinite(lo)) and np.all(np.isfinite(hi)) and np.all(hi > lo)):
        raise ValueError(f"{name}: need finite lo < hi on every axis, got lo={lo.tolist()}, hi={hi.tolist()}")
    return lo, hi


@dataclasses.dataclass
class FluidPart:
    """Fluid particles of one region: position [N, d], spacing [N], density [N], mass density [N]
    (mass = rho_mass * spacing^d), velocity [N, d], material index; lo/hi the region's box."""

    position: np.ndarray
    spacing: np.ndarray
    density: np.ndarray
    rho_mass: np.ndarray
    velocity: np.ndarray
    material: int
    lo: np.ndarray
    hi: np.ndarray

    def keep(self, sel: np.ndarray) -> None:
        for f in ("position", "spacing", "density", "rho_mass", "velocity"):
            setattr(self, f, getattr(self, f)[sel])


@dataclasses.dataclass
class WallPart:
    """Wall particles: position [M, d], spacing [M], material index, the nominal (finest) spacing, and the
    name of their layout block ("tank", "obstacle0", ...: what a ``PrescribedMotion`` names)."""

    position: np.ndarray
    spacing: np.ndarray
    material: int
    dx_nominal: float
    name: str = "walls"


def coarse_wall_spacing(fluids, lo, hi, dx: float, *, open_top: bool = True) -> float:
    """The smallest spacing of the fluid particles within 2 of their own spacings of a face of the tank
    [lo, hi] (the lid only when closed), at least dx: uniform walls at it match the fluid along every wall."""
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    s_min = np.inf
    for f in fluids:
        x, sp = f.position, f.spacing
        gap = np.minimum(x - lo, hi - x)
        if open_top:
            gap[:, -1] = x[:, -1] - lo[-1]
        near = np.min(gap, axis=1) < 2.0 * sp
        if near.any():
            s_min = min(s_min, float(sp[near].min()))
    return dx if not np.isfinite(s_min) else max(dx, s_min)


def fit_tank_walls(lo, hi, dx: float, layers: int, *, open_top: bool, open_axes=()) -> np.ndarray:
    """Uniform tank walls around [lo, hi]; an axis closed on both sides whose length is not a whole
    number n of dx is built on n dx and scaled to span [lo, hi] exactly (the wall then sits at the
    tank's faces, spacing off dx by < dx/(2 n L))."""
    lo, hi = np.asarray(lo, np.float64), np.asarray(hi, np.float64)
    d = lo.size
    top = hi.copy()
    scale = np.ones(d)
    for a in range(d):
        if a in open_axes or (open_top and a == d - 1):
            continue
        n = max(1, int(round((hi[a] - lo[a]) / dx)))
        if abs(n * dx - (hi[a] - lo[a])) > 1e-9 * (hi[a] - lo[a]):
            top[a] = lo[a] + n * dx
            scale[a] = (hi[a] - lo[a]) / (n * dx)
    walls = tank_walls(lo, top, dx, layers, open_top=open_top, open_axes=open_axes)
    if np.any(scale != 1.0):
        walls = lo + (walls - lo) * scale if np.any(lo != 0) else walls * scale
    return walls


def graded_walls(lo, hi, dx: float, layers: int, fine, law: dict, *, open_top: bool, fluids=()) -> GradedSet:
    """Graded tank walls. 2D: their spacing follows the layer law of the distance from ``fine`` (a list of
    regions of interest: spacing = min over them of graded_spacing) or a callable spacing field
    ``fine(position [M, 2]) -> [M]``. 3D: the walls continue the cells of the fluid parts ``fluids`` (added
    before the tank; they must tile the tank up to its closed faces) cell for cell
    (``_walls.continued_tank_walls``); ``fine`` only asks for graded walls."""
    if len(lo) == 3:
        if not fluids:
            raise ValueError("tank: 3D graded walls continue the fluid's cells; add the fluid before the tank")
        cells = GradedSet(np.concatenate([f.position for f in fluids]),
                          np.concatenate([f.spacing for f in fluids]))
        return continued_tank_walls(cells, lo, hi, layers, open_top=open_top)
    if callable(fine) and not isinstance(fine, (list, tuple)):
        spacing = fine
    else:
        rois = list(fine)
        if not rois:
            raise ValueError("tank fine: give at least one region of interest (or None for uniform walls)")
        spacing = lambda x: np.min([graded_spacing(x, r, **law) for r in rois], axis=0)
    return graded_tank_walls(lo, hi, spacing, layers, dx_min=dx, open_top=open_top)


def lid_particles(tank_box, lo, hi, dx: float, layers: int, dim: int) -> np.ndarray:
    """Wall particles of the lid of the open-topped tank ``tank_box`` = (lo, hi, open_top, open_axes) built by
    ``SceneBuilder.tank``: ``layers`` rows of spacing dx above hi, from lo - layers dx to hi + layers dx."""
    if tank_box is None or not tank_box[2]:
        raise ValueError("lid: build an open-topped tank first (tank(lo, hi, open_top=True))")
    lo, hi = check_corners("lid", lo, hi, dim)
    if np.any(np.abs(lo - tank_box[0]) > 1e-9) or np.any(np.abs(hi - tank_box[1]) > 1e-9):
        raise ValueError(f"lid: box {lo.tolist()}-{hi.tolist()} is not the tank's "
                         f"{tank_box[0].tolist()}-{tank_box[1].tolist()}")
    box_lo, box_hi = lo - layers * dx, hi + layers * dx
    box_lo[-1] = hi[-1]
    return obstacle_particles(box_lo, box_hi, dx, None).position


def obstacle_particles(lo, hi, spacing: float, law: dict | None) -> GradedSet:
    """A solid rectangular obstacle of wall particles: a lattice of ``spacing``, or (``law`` given,
    a graded model) graded from ``spacing`` at every face to the model's ratio inside."""
    if law is None or law["ratio"] == 1.0:
        x = lattice(lo, hi, spacing)
        return GradedSet(x, np.full(len(x), spacing))
    return graded_fill(lo, hi, dx_min=spacing, ratio=law["ratio"], growth=law["growth"],
                       roi=BoxSurface(faces="all", fill="inside"))


def overlaps_box(position, spacing, lo, hi) -> np.ndarray:
    """bool [N]: the particle's cell (side ``spacing``, centred on it) overlaps the box [lo, hi] by more
    than round-off (Chebyshev gap to the box < spacing / 2)."""
    gap = np.max(np.maximum(np.maximum(lo - position, position - hi), 0.0), axis=1)
    return gap < 0.5 * spacing * (1.0 - 1e-6)


def initial_density(x, m: Material, density, pressure, surface: float, gravity) -> np.ndarray:
    """Initial fluid density of ``SceneBuilder.fluid`` (its ``density`` / ``pressure`` arguments)."""
    n = len(x)
    if pressure is not None:
        if density is not None:
            raise ValueError("density: give density or pressure, not both")
        p = np.broadcast_to(np.asarray(pressure(x) if callable(pressure) else pressure, np.float64), (n,))
        with np.errstate(invalid="ignore"):
            rho = m.rho0 * (p * m.gamma / (m.rho0 * m.c0**2) + 1.0) ** (1.0 / m.gamma)
        if not np.all(np.isfinite(rho) & (rho > 0)):
            raise ValueError(f"pressure: below -rho0 c0^2/gamma = {-m.rho0 * m.c0**2 / m.gamma:.4g} somewhere "
                             "(no Tait density); raise c0 or add a background pressure")
        return rho
    if density is None:
        return np.full(n, m.rho0)
    if isinstance(density, str):
        if density != "hydrostatic":
            raise ValueError(f"density: must be None, 'hydrostatic', a number or a callable, got {density!r}")
        if gravity is None or gravity[-1] >= 0:
            raise ValueError("density: 'hydrostatic' needs gravity pointing down the last axis "
                             f"(gravity[-1] < 0), got gravity={gravity}")
        return hydrostatic_density(x, free_surface_y=surface, rho0=m.rho0, c0=m.c0, gamma=m.gamma,
                                   g=-gravity[-1])
    rho = np.broadcast_to(np.asarray(density(x) if callable(density) else density, np.float64), (n,))
    if not np.all(np.isfinite(rho) & (rho > 0)):
        raise ValueError("density: must be finite and > 0 everywhere")
    return np.array(rho)
