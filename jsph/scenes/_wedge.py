"""Shared construction of the 2D wedge water-entry scenes (``wedge_entry``, ``wedge_drop``).

A wedge of breadth B and deadrise beta (apex down, chines at half-breadth b = B/2 and height b tan beta above
the apex; ``heel`` rotates it about the apex) touches calm water of depth D in a tank of width W at t = 0
with velocity (vx, -V). Dummy-particle walls and body (Adami et al. 2012, no-slip), Tait EOS, hydrostatic
initial density, delta-SPH and Monaghan viscosity. Graded models (``graded`` = R > 1) keep dx in the impact
zone, a box around the wedge from the free surface down to half a breadth below it, and grade the rest of the
tank from it to R dx (the tank walls too); the wedge itself is at dx.
"""

from __future__ import annotations

import math

import numpy as np

from ..geometry import BoxSurface
from ._options import Option, positive, preflight, resolve_options

G = 9.81
RHO0 = 1000.0

COMMON = {
    "breadth": Option(1.2, float, "wedge breadth B [m] (chine to chine)", positive, "> 0"),
    "beta": Option(30.0, float, "deadrise angle [deg]", lambda v: 5 <= v <= 60, "5..60"),
    "depth": Option(1.1, float, "water depth D [m]", positive, "> 0"),
    "tank_width": Option(2.5, float, "tank width W [m] (the wedge enters at its centre)", positive, "> 0"),
    "c0_factor": Option(12.0, float, "c0 = factor * max(V, sqrt(g D))", lambda v: 5 <= v <= 1e4, "5 <= c0_factor <= 1e4"),
    "alpha": Option(0.02, float, "artificial viscosity alpha", lambda v: 0 <= v <= 2, "0..2"),
    "delta": Option(0.1, float, "delta-SPH coefficient (0 = off)", lambda v: 0 <= v <= 1, "0..1"),
}


def wedge_vertices(apex, breadth: float, beta_deg: float, heel_deg: float = 0.0) -> np.ndarray:
    """Triangle (apex, starboard chine, port chine) [3, 2], rotated by ``heel`` about the apex."""
    b = 0.5 * breadth
    rise = b * math.tan(math.radians(beta_deg))
    v = np.array([[0.0, 0.0], [b, rise], [-b, rise]])
    c, s = math.cos(math.radians(heel_deg)), math.sin(math.radians(heel_deg))
    return np.asarray(apex, np.float64) + v @ np.array([[c, s], [-s, c]])


def build_wedge(name: str, options: dict, given: dict, *, description: str, speed: float, vx: float, mass: float,
                free, heel: float = 0.0, inertia: float | None = None, default_dx: float = 0.01, t_end: float = 0.04, diagnostics=None,
                validate=None):
    """The scene (see the module docstring); ``free`` = (x, y, rotation) flags of the wedge's motion."""
    opts = resolve_options(name, options, given)
    dx = opts["dx"] or default_dx
    D, W, B = opts["depth"], opts["tank_width"], opts["breadth"]
    if B >= W:
        raise ValueError(f"breadth: {B} must be below the tank width {W}")
    if abs(heel) >= opts["beta"]:
        raise ValueError(f"heel: |{heel}| must be below the deadrise beta = {opts['beta']} (a chine would start "
                         "below the apex, under water)")
    preflight(name, opts, [0.0, 0.0], [W, D], dx, length=min(D, B * math.tan(math.radians(opts["beta"]))),
              minimum=8, tank=([0.0, 0.0], [W, D + B]))
    from ._builder import SceneBuilder

    b = SceneBuilder(name, options, given, dim=2, gravity=[0.0, -G], description=description)
    b.dx = dx
    c0 = opts["c0_factor"] * max(abs(speed), math.hypot(vx, 0.0), math.sqrt(G * D))
    b.material(rho0=RHO0, c0=c0, gamma=7.0)
    xc = 0.5 * W
    zone_lo, zone_hi = _impact_zone(xc, D, B, W, dx)
    if b.graded > 1.0:
        b.fluid([0.0, 0.0], [W, D], density="hydrostatic", roi=BoxSurface(lo=zone_lo, hi=zone_hi, fill="outside"))
        b.fluid(zone_lo, zone_hi, density="hydrostatic", surface=D, uniform=True)
    else:
        b.fluid([0.0, 0.0], [W, D], density="hydrostatic")
    b.tank([0.0, 0.0], [W, D + 0.5 * B], open_top=True,
           fine=[BoxSurface(lo=tuple(zone_lo), hi=tuple(zone_hi), fill="outside")])
    b.body(wedge_vertices((xc, D), B, opts["beta"], heel), mass=mass, inertia=inertia, velocity=(vx, -speed),
           free=free)
    pad = b.layers * float(b.walls[0].spacing.max()) + 0.1 * W
    b.domain([-pad, -pad], [W + pad, D + 2.0 * B + pad])
    body_rows = slice(b.n_fluid + b.n_wall, None)
    v_ref2 = speed**2 + vx**2

    def wedge_diagnostics(frame):
        """cp_max: the largest wedge-particle pressure / (rho V^2) (Adami extrapolation at the body particles)."""
        out = {"cp_max": float(np.max(frame["pressure"][body_rows], initial=0.0)) / (RHO0 * v_ref2)}
        return {**out, **(diagnostics(frame) if diagnostics is not None else {})}

    return b.build(t_end=t_end, alpha=opts["alpha"], delta=opts["delta"], u_ref=abs(speed), terms=_terms(opts),
                   diagnostics=wedge_diagnostics, validate=validate)


def _impact_zone(xc: float, D: float, B: float, W: float, dx: float):
    """The fine box of graded models: 0.75 B either side of the entry point, 0.5 B deep (whole cells)."""
    half = min(0.75 * B, 0.5 * W - 4 * dx)
    n_half, n_deep = int(round(half / dx)), int(round(min(0.5 * B, 0.8 * D) / dx))
    return np.array([xc - n_half * dx, D - n_deep * dx]), np.array([xc + n_half * dx, D])


def _terms(opts: dict) -> tuple:
    from ..physics import ArtificialViscosity, Continuity, DensityDiffusion, PressureGradient

    return (Continuity(), *([DensityDiffusion()] if opts["delta"] > 0 else []), PressureGradient(),
            ArtificialViscosity())


def wedge_series(path: str) -> dict:
    """(time [F], body position [F, 2], velocity [F, 2], force [F, 2]) of the first body of a run."""
    from ..io.hdf5 import read_diagnostics

    d = read_diagnostics(path)
    return {"time": d["time"], "position": d["body_position"][:, 0], "velocity": d["body_velocity"][:, 0],
            "force": d["body_force"][:, 0], "torque": d["body_torque"][:, 0, 0],
            "angle": d["body_orientation"][:, 0, 0], "n_penetrated": d.get("n_penetrated"), "cp_max": d["cp_max"]}


def penetration_figure(series: dict) -> dict:
    """{"n_penetrated_max": the most fluid particles inside the wedge in any frame} (empty without the count)."""
    n = series["n_penetrated"]
    return {} if n is None else {"n_penetrated_max": int(np.max(n))}
