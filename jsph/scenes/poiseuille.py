"""2D start-up plane Poiseuille flow (Morris, Fox & Zhu 1997 parameters).

Fluid between no-slip plates at y = 0 and y = L (Adami wall particles), periodic in x
(length 8 dx... ``length`` * L), driven from rest by a body force F along x:
nu = 1e-6 m^2/s, L = 1e-3 m, F = 2e-4 m/s^2, rho0 = 1000 kg/m^3 -> u_max = F L^2/(8 nu) = 2.5e-5 m/s.
Laminar viscosity of Morris et al. (1997), Laplacian-corrected by default (``viscous_correction``:
``physics.viscous_correction``, the plain operator's lattice viscosity is 1.35 % low at h = 1.23 dx, which made
the steady profile 1.4 % fast at every dx), Tait EOS with c0 = c0_factor * u_max.
Validation: u(y, t) against the series solution (``../shared/reference/05_analytic/
poiseuille_startup_morris1997_params.csv``) at t = 0.0225, 0.045, 0.1125, 0.225 s and steady state.
Default dx = L/30, t_end = 0.25 s (steady state needs t ~ 1 s: set t_end).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from ._options import Option, preflight, resolve_options

if TYPE_CHECKING:
    from ._scene import Scene

DESCRIPTION = "2D start-up Poiseuille flow (Morris et al. 1997); u(y,t) vs series solution"

OPTIONS = {
    "length": Option(0.25, float, "periodic channel length in units of L", lambda v: v > 0, "> 0"),
    "c0_factor": Option(10.0, float, "c0 = factor * u_max", lambda v: 2 <= v <= 1e4, "2 <= c0_factor <= 1e4"),
    "viscous_correction": Option(True, bool, "Laplacian-corrected Morris viscosity (s_i = d / tr B_i, "
                                 "physics.viscous_correction); false: the plain Morris operator"),
}

NU, L, F, RHO0, GAMMA = 1e-6, 1e-3, 2e-4, 1000.0, 7.0
U_MAX = F * L**2 / (8 * NU)
REFERENCE = "05_analytic/poiseuille_startup_morris1997_params.csv"


def build(**given) -> Scene:
    opts = resolve_options("poiseuille", OPTIONS, given)
    preflight("poiseuille", opts, [0.0, 0.0], [opts["length"] * L, L], opts["dx"] or L / 30, length=L,
              minimum=8)  # before the solver loads
    from ..physics import Continuity, CorrectedLaminarViscosity, LaminarViscosity, PressureGradient
    from ._analytic import PoiseuilleProfile
    from ._builder import SceneBuilder

    b = SceneBuilder("poiseuille", OPTIONS, given, dim=2, default_dx=L / 30, gravity=[F, 0.0],
                     description=DESCRIPTION)
    n_y = int(round(L / b.dx))
    b.dx = dx = L / n_y
    layers = b.layers
    n_x = max(int(round(opts["length"] * L / dx)), int(math.ceil(2 * b.kernel.support * b.h_ratio)) + 1)
    Lx = n_x * dx
    b.material(rho0=RHO0, c0=opts["c0_factor"] * U_MAX, gamma=GAMMA, nu=NU)
    b.fluid([0.0, 0.0], [Lx, L], roi=_walls_roi())
    b.tank([0.0, 0.0], [Lx, L], open_top=False, open_axes=(0,))
    b.domain([0.0, -layers * dx - L], [Lx, L + layers * dx + L], periodic=(True, False))
    nf = b.n_fluid

    def diagnostics(frame):
        y, u = frame["position"][:nf, 1], frame["velocity"][:nf, 0]
        exact = series(y, frame["time"])
        return {"u_rms_error_over_umax": float(np.sqrt(np.mean((u - exact) ** 2)) / U_MAX),
                "u_centre_over_umax": float(u[np.abs(y - 0.5 * L) < 0.6 * dx].mean() / U_MAX)}

    def validate(path):
        import h5py

        with h5py.File(path, "r") as f:
            times = f["time"][:]
            out = {}
            for t_ref in (0.0225, 0.045, 0.1125, 0.225, 1.0):
                if t_ref > times[-1] + 1e-12:
                    continue
                k = int(np.argmin(np.abs(times - t_ref)))
                x, v = f["particles/position"][k][:nf], f["particles/velocity"][k][:nf]
                err = np.abs(v[:, 0] - series(x[:, 1], times[k]))
                out[f"u_max_error_over_umax_t{t_ref:g}"] = float(err.max() / U_MAX)
        return out

    loss = PoiseuilleProfile("final u(y) vs the start-up series", nf, F, L, NU, U_MAX)
    viscosity = CorrectedLaminarViscosity() if opts["viscous_correction"] else LaminarViscosity()
    return b.build(t_end=0.25, u_ref=U_MAX, terms=(Continuity(), PressureGradient(), viscosity),
                   diagnostics=diagnostics, validate=validate, analytic_loss=loss)


def series(y, t, n_terms: int = 200):
    """Start-up Poiseuille velocity (Morris et al. 1997, signed so that u > 0 along F)."""
    y = np.asarray(y, float)
    u = F / (2 * NU) * y * (L - y)
    for n in range(n_terms):
        k = 2 * n + 1
        u = u - 4 * F * L**2 / (NU * math.pi**3 * k**3) * np.sin(k * math.pi * y / L) * math.exp(
            -(k**2) * math.pi**2 * NU * t / L**2)
    return u


def _walls_roi():
    """Graded models of the channel are fine at both plates and coarse on the centre line."""
    from ..geometry import BoxSurface

    return BoxSurface(faces=("-y", "+y"), fill="inside")
