"""2D hydrostatic tank: water of depth H at rest in a tank of width W with Adami walls.

Validation: p(y) against p = rho0 g (H - y) (``../shared/reference/05_analytic/
hydrostatic_tank_profile.csv``; Adami, Hu & Adams 2012). The particles are laid out with the Tait
density of p = rho0 g (H - y); with ``quiet_start`` (default) that state is then relaxed onto the discrete
equilibrium of the scheme (``jsph.run.settle``: the scheme with a velocity damping for 20 / omega, omega =
c0 pi / (2 H)), so the run starts at rest in balance instead of falling onto it and ringing.
The pressure term is kernel-gradient corrected by default (``gradient_correction``: L_i = M_i^-1 inside the
fluid, Bonet & Lok 1999), which removes the 0.32 % lattice-moment error of the uncorrected gradient at
h = 1.23 dx: the profile then has the slope of the weakly compressible column (docs/validation.md).
Options: depth H [m], width W [m], c0_factor (c0 = factor * sqrt(2 g H)), alpha, delta, gradient_correction,
quiet_start.
Default dx = H/30, t_end = 1 s (about 2 periods of the slowest sloshing mode are damped).
"""

from __future__ import annotations

import dataclasses
import math
from typing import TYPE_CHECKING

import numpy as np

from ._options import Option, positive, preflight, resolve_options

if TYPE_CHECKING:
    from ._scene import Scene

DESCRIPTION = "2D water column at rest in a walled tank; pressure profile vs rho g (H - y)"

OPTIONS = {
    "depth": Option(1.0, float, "water depth H [m]", positive, "> 0"),
    "width": Option(1.0, float, "tank width W [m]", positive, "> 0"),
    "c0_factor": Option(10.0, float, "c0 = factor * sqrt(2 g H)", lambda v: 2 <= v <= 1e4, "2 <= c0_factor <= 1e4"),
    "alpha": Option(0.05, float, "artificial viscosity alpha", lambda v: 0 <= v <= 2, "0..2"),
    "delta": Option(0.1, float, "delta-SPH coefficient (0 = off)", lambda v: 0 <= v <= 1, "0..1"),
    "gradient_correction": Option(True, bool, "kernel-gradient correction of the pressure term (Bonet & Lok 1999, "
                                  "physics.pressure.CorrectedPressureGradient; false: the seed's uncorrected form)"),
    "quiet_start": Option(True, bool, "relax the initial state onto the scheme's discrete equilibrium "
                          "(jsph.run.settle; false: start from the Tait state of p = rho0 g (H - y))"),
}

G = 9.81
RHO0 = 1000.0
GAMMA = 7.0


def build(**given) -> Scene:
    opts = resolve_options("hydrostatic", OPTIONS, given)
    H, W = opts["depth"], opts["width"]
    dx = opts["dx"] or H / 30
    preflight("hydrostatic", opts, [0.0, 0.0], [W, H], dx, length=min(H, W), minimum=8)  # before the solver loads
    from ._analytic import HydrostaticPressure
    from ._builder import SceneBuilder

    b = SceneBuilder("hydrostatic", OPTIONS, given, dim=2, gravity=[0.0, -G], description=DESCRIPTION)
    b.dx = dx
    c0 = opts["c0_factor"] * math.sqrt(2 * G * H)
    layers = b.layers
    b.material(rho0=RHO0, c0=c0, gamma=GAMMA)
    b.fluid([0.0, 0.0], [W, H], density="hydrostatic")
    b.tank([0.0, 0.0], [W, H + 2 * layers * dx], open_top=True)
    b.domain([-layers * dx - 0.5 * W, -layers * dx - 0.1 * H], [W * 1.5 + layers * dx, 2.0 * H + 2 * layers * dx])
    nf = b.n_fluid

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

    scene = b.build(t_end=1.0, alpha=opts["alpha"], delta=opts["delta"], u_ref=0.0,
                    terms=_terms(opts), diagnostics=diagnostics,
                    validate=validate)
    if opts["quiet_start"]:
        from ..run.settle import settle

        scene = settle(scene)
    loss = HydrostaticPressure.create("final pressure vs rho0 g (H - y)", scene.particles, nf,
                                      depth=H, g=G, rho0=RHO0, dx=dx)
    return dataclasses.replace(scene, analytic_loss=loss)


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


def _terms(opts: dict) -> tuple:
    """Continuity (+ delta-SPH when delta > 0), pressure gradient (kernel-gradient corrected by default),
    Monaghan viscosity."""
    from ..physics import (
        ArtificialViscosity,
        Continuity,
        CorrectedPressureGradient,
        DensityDiffusion,
        PressureGradient,
    )

    pressure = CorrectedPressureGradient() if opts["gradient_correction"] else PressureGradient()
    return (Continuity(), *([DensityDiffusion()] if opts["delta"] > 0 else []), pressure, ArtificialViscosity())
