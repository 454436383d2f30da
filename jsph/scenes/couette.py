"""2D start-up plane Couette flow (Morris, Fox & Zhu 1997, J. Comput. Phys. 136:214-226).

Fluid at rest between plates at y = 0 (fixed) and y = L (sliding along x at v0 from t = 0), periodic
in x (length ``length`` * L), Adami et al. (2012) no-slip wall particles on both plates:
nu = 1e-6 m^2/s, L = 1e-3 m, rho0 = 1000 kg/m^3, v0 = 2.5e-5 m/s (Re = v0 L / nu = 0.025). The value of
v0 is the Poiseuille u_max (``poiseuille.py``) chosen by the reference file; the v0 of Morris et al.
(1997) was NOT verified from the paper. Series solution (Morris et al. 1997, in the form of
``../shared/reference/05_analytic/couette_startup_morris1997_params.csv``):

    u(y, t) = v0 y / L + sum_{n>=1} 2 v0 / (n pi) (-1)^n sin(n pi y / L) exp(-nu n^2 pi^2 t / L^2)

The top plate is its own wall block that stays in place and moves tangentially (``SlidingWall``, as the
cavity lid): the ghost velocity 2 v0 - vtilde drives the flow. It is built as a wall block exactly one
period wide above the fluid (block "obstacle0"; ``SceneBuilder.lid`` would overhang the periodic axis);
the bottom plate is the tank (block "tank", open top, open along x). Laminar viscosity of Morris et al.
(1997), Laplacian-corrected by default (``viscous_correction``, ``physics.viscous_correction``), continuity,
Tait EOS with c0 = c0_factor * v0, no body force.
Validation: max and RMS of |u - u(y, t)| / v0 over the fluid particles at t = 0.0225, 0.045, 0.1125,
0.225 s and at steady state (t = 1 s). Default dx = L/30, t_end = 0.25 s (steady state: t_end = 1).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from ._options import Option, positive, preflight, resolve_options

if TYPE_CHECKING:
    from ._scene import Scene

DESCRIPTION = "2D start-up Couette flow (Morris et al. 1997); u(y,t) vs series solution"

OPTIONS = {
    "length": Option(0.25, float, "periodic channel length in units of L", positive, "length > 0"),
    "c0_factor": Option(10.0, float, "c0 = factor * v0 (the plate speed; Mach 0.5 .. 1e-4)", lambda v: 2 <= v <= 1e4,
                        "2 <= c0_factor <= 1e4"),
    "viscous_correction": Option(True, bool, "Laplacian-corrected Morris viscosity (s_i = d / tr B_i, "
                                 "physics.viscous_correction); false: the plain Morris operator"),
}

NU, L, V0, RHO0, GAMMA = 1e-6, 1e-3, 2.5e-5, 1000.0, 7.0
T_REF = (0.0225, 0.045, 0.1125, 0.225, 1.0)
REFERENCE = "05_analytic/couette_startup_morris1997_params.csv"


def build(**given) -> Scene:
    opts = resolve_options("couette", OPTIONS, given)
    preflight("couette", opts, [0.0, 0.0], [opts["length"] * L, L], opts["dx"] or L / 30, length=L,
              minimum=8)  # before the solver loads
    from ..integrator.motion import SlidingWall
    from ..physics import Continuity, CorrectedLaminarViscosity, LaminarViscosity, PressureGradient
    from ._builder import SceneBuilder

    b = SceneBuilder("couette", OPTIONS, given, dim=2, default_dx=L / 30, description=DESCRIPTION)
    n_y = round(L / b.dx)
    b.dx = dx = L / n_y
    layers = b.layers
    n_x = max(round(opts["length"] * L / dx), math.ceil(2 * b.kernel.support * b.h_ratio) + 1)
    Lx = n_x * dx
    b.material(rho0=RHO0, c0=opts["c0_factor"] * V0, gamma=GAMMA, nu=NU)
    b.fluid([0.0, 0.0], [Lx, L], roi=_walls_roi())
    b.tank([0.0, 0.0], [Lx, L], open_top=True, open_axes=(0,))  # the fixed plate y <= 0
    b.obstacle([0.0, L], [Lx, L + layers * dx], spacing=dx)  # the sliding plate y >= L: block "obstacle0"
    b.domain([0.0, -layers * dx - L], [Lx, L + layers * dx + L], periodic=(True, False))
    nf = b.n_fluid

    def diagnostics(frame):
        y, u = frame["position"][:nf, 1], frame["velocity"][:nf, 0]
        exact = series(y, frame["time"])
        return {"u_rms_error_over_v0": float(np.sqrt(np.mean((u - exact) ** 2)) / V0),
                "u_centre_over_v0": float(u[np.abs(y - 0.5 * L) < 0.6 * dx].mean() / V0)}

    def validate(path):
        return profile_errors(path, nf)

    viscosity = CorrectedLaminarViscosity() if opts["viscous_correction"] else LaminarViscosity()
    return b.build(t_end=0.25, u_ref=V0, terms=(Continuity(), PressureGradient(), viscosity),
                   motions=(SlidingWall("obstacle0", (V0, 0.0)),), diagnostics=diagnostics, validate=validate)


def series(y, t, n_terms: int = 2000):
    """Start-up Couette velocity u(y, t) [N] at heights y [N] (Morris et al. 1997), terms up to ``n_terms``
    or until exp(-nu n^2 pi^2 t / L^2) < 1e-17 (t = 0 needs all of them: the sum converges slowly at y = L)."""
    y = np.asarray(y, float)
    u = V0 * y / L
    for n in range(1, n_terms + 1):
        decay = math.exp(-NU * n**2 * math.pi**2 * t / L**2)
        if decay < 1e-17:
            break
        u = u + 2 * V0 / (n * math.pi) * (-1) ** n * np.sin(n * math.pi * y / L) * decay
    return u


def profile_errors(path: str, nf: int, times=T_REF) -> dict:
    """max and RMS over the ``nf`` fluid particles of |u - series| / v0 in the frame nearest each of ``times``
    (the series at that frame's own time; times after the last frame are left out), plus the frame times."""
    import h5py

    out = {}
    with h5py.File(path, "r") as f:
        t_frames = f["time"][:]
        for t_ref in times:
            if t_ref > t_frames[-1] * (1 + 1e-6):  # frame times are float32 (t_end = 0.1125 is 0.11249999...)
                continue
            k = int(np.argmin(np.abs(t_frames - t_ref)))
            x, v = f["particles/position"][k][:nf], f["particles/velocity"][k][:nf]
            err = np.abs(v[:, 0] - series(x[:, 1], float(t_frames[k]))) / V0
            out[f"u_max_error_over_v0_t{t_ref:g}"] = float(err.max())
            out[f"u_rms_error_over_v0_t{t_ref:g}"] = float(np.sqrt(np.mean(err**2)))
            out[f"t_frame_t{t_ref:g}"] = float(t_frames[k])
    return out


def _walls_roi():
    """Graded models of the channel are fine at both plates and coarse on the centre line."""
    from ..geometry import BoxSurface

    return BoxSurface(faces=("-y", "+y"), fill="inside")
