"""3D dam break with a box obstacle (SPHERIC benchmark 2; Kleefsman et al. 2005), coarse by default.

Tank [0, 3.22] x [0, 1] x [0, tank_height] (open top), water column [1.992, 3.22] x [0, 1] x [0, 0.55]
at the x = 3.22 end, box obstacle 0.16 x 0.40 x 0.161 m centred at x = 0.72, y = 0.5 on the floor
(the coordinates of the data file, ``../shared/reference/03_dam_break/geometry_and_setup.md``).
Walls and obstacle are dummy particles (Adami et al. 2012). c0 = 10 sqrt(2 g 0.55).
Validation: water heights H1-H4 at x = 0.496, 0.992, 1.488, 2.638 m (y = 0.5) against the MARIN data
(``kleefsman_2005_spheric2_water_heights_H1_H4_20ms.csv``). Default dx = 0.06 m, t_end = 1.2 s.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from ._options import Option, preflight, resolve_options

if TYPE_CHECKING:
    from ._scene import Scene

DESCRIPTION = "3D dam break with obstacle (SPHERIC 2, Kleefsman 2005); water heights H1-H4"

OPTIONS = {
    "tank_height": Option(0.8, float, "height of the tank walls [m]", lambda v: 0.6 <= v <= 2, "0.6..2"),
    "alpha": Option(0.05, float, "artificial viscosity alpha", lambda v: 0 <= v <= 2, "0..2"),
    "delta": Option(0.1, float, "delta-SPH coefficient (0 = off)", lambda v: 0 <= v <= 1, "0..1"),
}

G, RHO0, GAMMA = 9.81, 1000.0, 7.0
TANK = (3.22, 1.0)
COLUMN = (1.228, 1.0, 0.55)
OBSTACLE_CENTRE, OBSTACLE_SIZE = (0.72, 0.5), (0.16, 0.40, 0.161)
GAUGES = {"H1": 0.496, "H2": 0.992, "H3": 1.488, "H4": 2.638}
REFERENCE = "03_dam_break/kleefsman_2005_spheric2_water_heights_H1_H4_20ms.csv"


def build(**given) -> Scene:
    opts = resolve_options("dam_break_3d", OPTIONS, given)
    Lx, Ly = TANK
    preflight("dam_break_3d", opts, [Lx - COLUMN[0], 0.0, 0.0], [Lx, COLUMN[1], COLUMN[2]],
              opts["dx"] or 0.06, length=COLUMN[2], minimum=5,  # before the solver loads
              tank=([0.0, 0.0, 0.0], [Lx, Ly, opts["tank_height"]]))
    from ._builder import SceneBuilder

    b = SceneBuilder("dam_break_3d", OPTIONS, given, dim=3, default_dx=0.06, gravity=[0.0, 0.0, -G],
                     description=DESCRIPTION)
    dx = b.dx
    H0 = COLUMN[2]
    b.material(rho0=RHO0, c0=10.0 * math.sqrt(2 * G * H0), gamma=GAMMA)
    b.fluid([Lx - COLUMN[0], 0.0, 0.0], [Lx, COLUMN[1], COLUMN[2]], density="hydrostatic")
    # the walls span exactly [0, Lx] x [0, Ly] (a lattice of dx stretched to fit)
    b.tank([0.0, 0.0, 0.0], [Lx, Ly, opts["tank_height"]], open_top=True)
    ox, oy = OBSTACLE_CENTRE
    sx, sy, sz = OBSTACLE_SIZE
    b.obstacle([ox - sx / 2, oy - sy / 2, 0.0], [ox + sx / 2, oy + sy / 2, sz], spacing=min(dx, sx / 2))
    pad = b.layers * dx
    b.domain([-pad - 0.1, -pad - 0.1, -pad - 0.1], [Lx + pad + 0.1, Ly + pad + 0.1, 3.0])
    nf = b.n_fluid

    def diagnostics(frame):
        return water_heights(frame["position"][:nf], dx)

    def validate(path):
        from ..io.hdf5 import read_diagnostics

        return height_errors(read_diagnostics(path))

    return b.build(t_end=1.2, alpha=opts["alpha"], delta=opts["delta"], u_ref=math.sqrt(2 * G * H0),
                   terms=_terms(opts), diagnostics=diagnostics,
                   validate=validate)


def water_heights(x, dx) -> dict:
    """Water height at each gauge: top of the fluid within 1.5 dx (horizontally) of (x_g, 0.5)."""
    out = {}
    for name, xg in GAUGES.items():
        near = (np.abs(x[:, 0] - xg) < 1.5 * dx) & (np.abs(x[:, 1] - 0.5) < 1.5 * dx)
        out[name] = float(x[near, 2].max() + 0.5 * dx) if near.any() else 0.0
    return out


def height_errors(diag: dict) -> dict:
    """Mean |H_sim - H_exp| per gauge over the simulated time (m), from 20 ms samples."""
    from ..reference import read

    ref = read(REFERENCE)
    t_ref = ref["t_s"]
    sel = t_ref <= diag["time"][-1]
    out = {}
    for name in GAUGES:
        col = next(k for k in ref if k.startswith(name + "_"))
        sim = np.interp(t_ref[sel], diag["time"], diag[name])
        out[f"{name}_mean_abs_error_m"] = float(np.mean(np.abs(sim - ref[col][sel])))
    return out


def _terms(opts: dict) -> tuple:
    """Continuity (+ delta-SPH when delta > 0), pressure gradient, Monaghan viscosity."""
    from ..physics import ArtificialViscosity, Continuity, DensityDiffusion, PressureGradient

    return (Continuity(), *([DensityDiffusion()] if opts["delta"] > 0 else []), PressureGradient(),
            ArtificialViscosity())
