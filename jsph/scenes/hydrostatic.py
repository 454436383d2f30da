"""2D hydrostatic tank: water of depth H at rest in a tank of width W with Adami walls.

Validation: after settling, p(y) against p = rho0 g (H - y) (``../shared/reference/05_analytic/
hydrostatic_tank_profile.csv``; Adami, Hu & Adams 2012). Initial density is the exact Tait
hydrostatic state, so there is no initial pressure shock.
Options: depth H [m], width W [m], c0_factor (c0 = factor * sqrt(2 g H)), alpha, delta.
Default dx = H/30, t_end = 1 s (about 2 periods of the slowest sloshing mode are damped).
"""

from __future__ import annotations

import math

import numpy as np

from ..geometry import lattice
from ..params import Params
from ..space import Box
from ._common import assemble, fluid_fill, check_resolution, kernel_and_ratio, resolve_options
from ._scene import Option, Scene, positive, stable_dt
from ._walls import tank_walls, wall_layers_needed

DESCRIPTION = "2D water column at rest in a walled tank; pressure profile vs rho g (H - y)"

OPTIONS = {
    "depth": Option(1.0, float, "water depth H [m]", positive, "> 0"),
    "width": Option(1.0, float, "tank width W [m]", positive, "> 0"),
    "c0_factor": Option(10.0, float, "c0 = factor * sqrt(2 g H)", lambda v: v >= 2, ">= 2"),
    "alpha": Option(0.05, float, "artificial viscosity alpha", lambda v: 0 <= v <= 2, "0..2"),
    "delta": Option(0.1, float, "delta-SPH coefficient (0 = off)", lambda v: 0 <= v <= 1, "0..1"),
}

G = 9.81
RHO0 = 1000.0
GAMMA = 7.0


def build(**given) -> Scene:
    opts = resolve_options("hydrostatic", OPTIONS, given)
    H, W = opts["depth"], opts["width"]
    dx = opts["dx"] or H / 30
    check_resolution("hydrostatic", dx, min(H, W), 8)
    kernel, h_ratio = kernel_and_ratio(opts)
    c0 = opts["c0_factor"] * math.sqrt(2 * G * H)
    layers = wall_layers_needed(kernel.support, h_ratio)
    fluid, fluid_dx = fluid_fill(opts, [0.0, 0.0], [W, H], dx)
    walls = tank_walls([0.0, 0.0], [W, H + 2 * layers * dx], dx, layers, open_top=True)
    rho = hydrostatic_rho(fluid[:, 1], H, c0)
    box = Box([-layers * dx - 0.5 * W, -layers * dx - 0.1 * H], [W * 1.5 + layers * dx, 2.0 * H + 2 * layers * dx])
    p, scheme, search, dtype = assemble(
        fluid_x=fluid, fluid_dx=fluid_dx, wall_x=walls, wall_dx=dx, rho_fluid=rho, rho_wall=RHO0, box=box, opts=opts,
        kernel=kernel, h_ratio=h_ratio, scheme_kwargs=dict(density_diffusion=opts["delta"] > 0))
    params = Params.create(dim=2, h_ratio=h_ratio, alpha=opts["alpha"], c0=c0, rho0=RHO0, gamma=GAMMA,
                           gravity=[0.0, -G], delta=opts["delta"], dtype=dtype)
    dt = stable_dt(h_min=h_ratio * dx, c0=c0, u_ref=0.0, g=G)
    nf = scheme.n_fluid

    def diagnostics(frame):
        y, pr = frame["position"][:nf, 1], frame["pressure"][:nf]
        err = (pr - RHO0 * G * (H - y)) / (RHO0 * G * H)
        interior = (y > 3 * dx) & (y < H - 3 * dx)
        return {"pressure_rms_error": float(np.sqrt(np.mean(err[interior] ** 2))),
                "max_speed": float(np.max(np.linalg.norm(frame["velocity"][:nf], axis=1)))}

    def validate(path):
        from ..io.hdf5 import read_frame

        fr = read_frame(path, -1)
        prof = pressure_profile(fr["position"][:nf, 1], fr["pressure"][:nf], H)
        return {"pressure_rms_error_rel": diagnostics(fr)["pressure_rms_error"], "profile": prof,
                "max_speed_over_sqrt_gH": diagnostics(fr)["max_speed"] / math.sqrt(G * H)}

    return Scene("hydrostatic", {**opts, "dx": dx, "t_end": opts["t_end"] or 1.0}, p, params, scheme, dt,
                 opts["t_end"] or 1.0, search, diagnostics, validate, DESCRIPTION)


def hydrostatic_rho(y, H, c0):
    """Exact Tait hydrostatic density rho0 (1 + gamma g (H - y)/c0^2)^(1/gamma)."""
    return RHO0 * (1.0 + GAMMA * G * (H - y) / c0**2) ** (1.0 / GAMMA)


def pressure_profile(y, p, H, bins=10):
    """Binned mean p/(rho0 g H) against y/H (rows: y_over_H, p_sim, p_exact)."""
    edges = np.linspace(0, H, bins + 1)
    out = []
    for a, b in zip(edges[:-1], edges[1:]):
        sel = (y >= a) & (y < b)
        if sel.any():
            yc = 0.5 * (a + b)
            out.append((yc / H, float(p[sel].mean() / (RHO0 * G * H)), 1 - yc / H))
    return out
