"""2D lid-driven cavity: the unit square, a lid sliding at U = 1, Re = U L / nu (Ghia et al. 1982).

Walls are Adami et al. (2012) dummy particles on all four sides; the lid is its own wall block
("lid", the top layers across the full width, corners included) that stays in place and moves
tangentially (``SlidingWall``): the no-slip ghost velocity 2 u_lid - vtilde drives the flow. Scheme:
continuity + delta-SPH, pressure gradient, Morris laminar viscosity, consistent particle shifting
(``physics/ale.py``, Sun et al. 2019) with no background pressure (a background pressure in the
momentum equation is a zero-order error force on disordered particles; the shift keeps the
distribution regular instead). Tait EOS, c0 = 10 U.
Validation: u(0.5, y) and v(x, 0.5) (Shepard-normalised kernel interpolation of the last frame) against
Ghia et al. (1982), ``../shared/reference/05_analytic/ghia1982_ldc_*_centreline.csv``; error in units of U.
Default dx = 1/50, t_end = 20 (Re = 100 is steady to < 0.5 % of U by t ~ 15; Re = 1000 needs dx <= 1/100
and t ~ 50).
"""

from __future__ import annotations

import dataclasses
from typing import TYPE_CHECKING

import numpy as np

from ._options import Option, preflight, pressure_form_option, resolve_options

if TYPE_CHECKING:
    from ._scene import Scene

DESCRIPTION = "2D lid-driven cavity (Re = 100 / 1000); centre-line velocities vs Ghia et al. (1982)"

OPTIONS = {
    "re": Option(100.0, float, "Reynolds number U L / nu", lambda v: 1 <= v <= 1e4, "1..1e4"),
    "c0": Option(10.0, float, "sound speed (U = 1)", lambda v: v >= 2, ">= 2"),
    "background_pressure": Option(0.0, float, "background pressure in units of rho U^2", lambda v: v >= 0, ">= 0"),
    "delta": Option(0.1, float, "delta-SPH coefficient (0 = off)", lambda v: 0 <= v <= 1, "0..1"),
    "ale": Option(True, bool, "consistent shifting (Sun et al. 2019); false: the plain shift after each step"),
    "pressure": pressure_form_option("symmetric"),
    "viscous_correction": Option(False, bool, "Laplacian-corrected Morris viscosity (s_i = d / tr B_i, "
                                 "physics.viscous_correction; off by default: not measured on the cavity); "
                                 "false: the plain Morris operator"),
}

GAMMA = 7.0
U, L, RHO0 = 1.0, 1.0, 1.0
GHIA_U = "05_analytic/ghia1982_ldc_u_vertical_centreline.csv"
GHIA_V = "05_analytic/ghia1982_ldc_v_horizontal_centreline.csv"


def build(**given) -> Scene:
    opts = resolve_options("cavity", OPTIONS, given)
    preflight("cavity", opts, [0.0, 0.0], [L, L], opts["dx"] or L / 50, length=L, minimum=10)
    from ..integrator.motion import SlidingWall
    from ..physics import Continuity, CorrectedLaminarViscosity, DensityDiffusion, LaminarViscosity, ParticleShifting
    from ..physics.ale import ale_shifting_terms
    from ..physics.pressure import PRESSURE_FORMS
    from ._builder import SceneBuilder

    b = SceneBuilder("cavity", OPTIONS, given, dim=2, default_dx=L / 50, description=DESCRIPTION)
    b.dx = L / round(L / b.dx)
    layers = b.layers
    nu = U * L / opts["re"]
    b.material(rho0=RHO0, c0=opts["c0"], gamma=GAMMA, nu=nu, background_pressure=opts["background_pressure"] * U**2)
    b.fluid([0.0, 0.0], [L, L], mass="reference")
    b.tank([0.0, 0.0], [L, L], open_top=True)
    b.lid([0.0, 0.0], [L, L])
    b.domain([-2 * layers * b.dx, -2 * layers * b.dx], [L + 2 * layers * b.dx, L + 2 * layers * b.dx])
    dt = b.stable_dt(u_ref=U)
    nf = b.n_fluid
    re = opts["re"]

    def diagnostics(frame):
        v = frame["velocity"][:nf]
        return {"max_speed": float(np.max(np.linalg.norm(v, axis=1))),
                "kinetic_energy": float(0.5 * np.sum(frame["mass"][:nf] * np.sum(v * v, 1)))}

    def validate(path):
        return steady_centreline_errors(path, nf, re, b.kernel)

    shift = ale_shifting_terms() if opts["ale"] else (ParticleShifting(),)
    # no gravity: the Fourtakas correction is exactly zero, so it is not evaluated (same result to round-off;
    # a gravity set later with --param / with_params would run without it)
    pressure = PRESSURE_FORMS[opts["pressure"]]()
    terms = (Continuity(), *([DensityDiffusion(hydrostatic=False)] if opts["delta"] > 0 else []), pressure,
             (CorrectedLaminarViscosity() if opts["viscous_correction"] else LaminarViscosity()), *shift)
    scene = b.build(t_end=20.0, dt=dt, delta=opts["delta"], shifting=U / opts["c0"], terms=terms,
                    motions=(SlidingWall("lid", (U, 0.0)),), diagnostics=diagnostics, validate=validate)
    from ._scene import DISORDER_SLACK  # the lid-driven vortex outgrew K = 25 at t = 0.04 s (K = 30 holds)

    return dataclasses.replace(scene, neighbor_slack=DISORDER_SLACK)


def interpolate(frame, nf: int, points, kernel):
    """Shepard-normalised kernel interpolation of the fluid velocity at ``points`` [P, 2] (each particle's h)."""
    import jax.numpy as jnp

    x, v, m, rho, h = (np.asarray(frame[k])[:nf] for k in ("position", "velocity", "mass", "density", "h"))
    r = np.linalg.norm(points[:, None, :] - x[None], axis=-1)
    w = np.asarray(kernel.w(jnp.asarray(r), jnp.asarray(h[None, :]), 2)) * (m / rho)[None]
    return (w @ v) / np.maximum(w.sum(1), 1e-300)[:, None]


#: the steady profiles are averaged over the frames of the last quarter of the run (``steady_centreline_errors``)
STEADY_FRACTION = 0.25


def steady_centreline_errors(path: str, nf: int, re: float, kernel) -> dict:
    """``centreline_errors`` of the profiles averaged over the frames with t >= (1 - STEADY_FRACTION) t_last
    (Ghia's solution is the steady one; a single frame carries the particle noise: on the dx = 1/25 run to
    t = 8 the u RMS error of single frames between t = 5 and 8 ranged over 2.2-4.5 % of U, in two runs whose
    states differ only by round-off), plus the last frame's own errors (``*_last``)."""
    from ..io.hdf5 import open_h5, read_frame

    with open_h5(path) as f:
        times = np.asarray(f["time"][:], np.float64)
    frames = [read_frame(path, int(k)) for k in np.flatnonzero(times >= (1 - STEADY_FRACTION) * times[-1])]
    out = centreline_errors(frames, nf, re, kernel)
    last = centreline_errors(frames[-1], nf, re, kernel)
    out.update({f"{k}_last": v for k, v in last.items() if k != "t_final"})
    out["n_frames_averaged"] = len(frames)
    return out


def centreline_errors(frames, nf: int, re: float, kernel) -> dict:
    """u(0.5, y) and v(x, 0.5) against Ghia et al. (1982) at ``re`` (100, 400, 1000, ...): max and RMS error / U.
    ``frames``: one frame, or a list of frames whose profiles are averaged (t_final: the last one's time)."""
    from ..reference import read

    col = f"Re{round(re)}"
    gu, gv = read(GHIA_U), read(GHIA_V)
    if col not in gu:
        return {}
    frames = frames if isinstance(frames, (list, tuple)) else [frames]
    yu = gu["y"]
    xv = gv["x"]
    inner_u = (yu > 0) & (yu < 1)  # the wall values are boundary conditions, not results
    inner_v = (xv > 0) & (xv < 1)
    pu = np.stack([np.full(inner_u.sum(), 0.5), yu[inner_u]], 1)
    pv = np.stack([xv[inner_v], np.full(inner_v.sum(), 0.5)], 1)
    u = np.mean([interpolate(fr, nf, pu, kernel)[:, 0] for fr in frames], axis=0)
    v = np.mean([interpolate(fr, nf, pv, kernel)[:, 1] for fr in frames], axis=0)
    eu, ev = (u - gu[col][inner_u]) / U, (v - gv[col][inner_v]) / U
    return {"t_final": float(frames[-1]["time"]), "u_centreline_max_error": float(np.abs(eu).max()),
            "v_centreline_max_error": float(np.abs(ev).max()),
            "u_centreline_rms_error": float(np.sqrt(np.mean(eu**2))),
            "v_centreline_rms_error": float(np.sqrt(np.mean(ev**2)))}
