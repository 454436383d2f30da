"""2D Taylor-Green vortex in the periodic unit box, Re = U L / nu = 100.

u = -U e^{bt} cos(2 pi x) sin(2 pi y), v = U e^{bt} sin(2 pi x) cos(2 pi y), b = -8 pi^2 / Re;
initial pressure p = -(rho U^2/4)(cos 4 pi x + cos 4 pi y) through the EOS (Tait, gamma = 7)
with a background pressure p_b that keeps p > 0 (tensile-instability control).
Validation: max|u|(t) against U exp(-8 pi^2 t / Re) (``../shared/reference/05_analytic/
taylor_green_2d_Re100_decay.csv``). Default dx = 1/50 (2500 particles), t_end = 0.5.
"""

from __future__ import annotations

import math

import numpy as np

from ..geometry import lattice
from ..params import Params
from ..space import Box
from ._common import assemble, fluid_fill, check_resolution, kernel_and_ratio, resolve_options
from ._scene import Option, Scene, stable_dt

DESCRIPTION = "2D periodic Taylor-Green vortex, Re = 100; u_max decay vs exp(-8 pi^2 t/Re)"

OPTIONS = {
    "re": Option(100.0, float, "Reynolds number U L / nu", lambda v: 1 <= v <= 1e4, "1..1e4"),
    "c0": Option(10.0, float, "sound speed (U = 1)", lambda v: v >= 2, ">= 2"),
    "background_pressure": Option(1.0, float, "background pressure / (rho0 c0^2 / gamma) ... in units of rho U^2",
                                  lambda v: v >= 0, ">= 0"),
    "shifting": Option(True, bool, "particle shifting (Sun et al. 2017)"),
    "alpha": Option(0.0, float, "artificial viscosity alpha", lambda v: 0 <= v <= 2, "0..2"),
}

GAMMA = 7.0


def build(**given) -> Scene:
    opts = resolve_options("taylor_green", OPTIONS, given)
    dx = opts["dx"] or 1.0 / 50
    check_resolution("taylor_green", dx, 1.0, 10)
    n_side = int(round(1.0 / dx))
    dx = 1.0 / n_side
    kernel, h_ratio = kernel_and_ratio(opts)
    re, c0, U, rho0 = opts["re"], opts["c0"], 1.0, 1.0
    nu = U / re
    x, fluid_dx = fluid_fill(opts, [0.0, 0.0], [1.0, 1.0], dx)
    u, v = exact_velocity(x, 0.0, re)
    p_b = opts["background_pressure"] * rho0 * U**2
    p_init = -0.25 * rho0 * U**2 * (np.cos(4 * np.pi * x[:, 0]) + np.cos(4 * np.pi * x[:, 1]))
    rho = rho0 * (p_init * GAMMA / (rho0 * c0**2) + 1.0) ** (1.0 / GAMMA)
    box = Box([0.0, 0.0], [1.0, 1.0], periodic=(True, True))
    p, scheme, search, dtype = assemble(
        fluid_x=x, fluid_dx=fluid_dx, wall_x=np.zeros((0, 2)), wall_dx=dx, rho_fluid=rho, rho_wall=rho0, box=box,
        opts=opts, kernel=kernel, h_ratio=h_ratio, velocity=np.stack([u, v], 1), rho_mass=rho0,
        scheme_kwargs=dict(laminar_viscosity=True, artificial_viscosity=opts["alpha"] > 0,
                           shifting=opts["shifting"]))
    # masses from the reference density (rho_mass=rho0 above): sum m = rho0 * area exactly
    dt = stable_dt(h_min=h_ratio * dx, c0=c0, u_ref=U, nu=nu)
    params = Params.create(dim=2, h_ratio=h_ratio, alpha=opts["alpha"], c0=c0, rho0=rho0, gamma=GAMMA,
                           viscosity=rho0 * nu, background_pressure=p_b, shifting=U * dt / (h_ratio * dx),
                           dtype=dtype)
    t_end = opts["t_end"] or 0.5

    def diagnostics(frame):
        vel = frame["velocity"]
        vmax = float(np.max(np.linalg.norm(vel, axis=1)))
        return {"umax": vmax, "umax_exact": math.exp(-8 * math.pi**2 * frame["time"] / re),
                "amplitude": mode_amplitude(frame["position"], vel, frame["mass"])}

    def validate(path):
        from ..io.hdf5 import read_diagnostics

        return decay_errors(read_diagnostics(path), re)

    return Scene("taylor_green", {**opts, "dx": dx, "t_end": t_end}, p, params, scheme, dt, t_end, search,
                 diagnostics, validate, DESCRIPTION)


def exact_velocity(x, t, re):
    b = -8 * math.pi**2 / re
    e = math.exp(b * t)
    u = -e * np.cos(2 * np.pi * x[:, 0]) * np.sin(2 * np.pi * x[:, 1])
    v = e * np.sin(2 * np.pi * x[:, 0]) * np.cos(2 * np.pi * x[:, 1])
    return u, v


def mode_amplitude(x, vel, mass) -> float:
    """Least-squares amplitude A of the Taylor-Green mode in the particle velocities:
    A = sum m (u . phi) / sum m |phi|^2, phi = (-cos 2 pi x sin 2 pi y, sin 2 pi x cos 2 pi y).

    Unlike max|u| (one particle's value, which carries the particle noise of WCSPH) it averages
    over all particles, so its decay is a clean measure of the viscous decay rate.
    """
    cx, sx = np.cos(2 * np.pi * x[:, 0]), np.sin(2 * np.pi * x[:, 0])
    cy, sy = np.cos(2 * np.pi * x[:, 1]), np.sin(2 * np.pi * x[:, 1])
    phi = np.stack([-cx * sy, sx * cy], axis=1)
    m = np.asarray(mass, np.float64)[:, None]
    return float(np.sum(m * vel * phi) / np.sum(m * phi * phi))


def decay_errors(diag: dict, re: float) -> dict:
    """Validation figures from the diagnostics time series: u_max / u_max(0) and the mode amplitude
    A / A(0) against exp(-8 pi^2 t / Re), and the decay rate fitted to log A (least squares)."""
    t = np.asarray(diag["time"], np.float64)
    exact = np.exp(-8 * math.pi**2 * t / re)
    # normalise by the sampled initial values (a lattice does not sample max|u| = U exactly)
    rel = np.abs(diag["umax"] / diag["umax"][0] / exact - 1.0)
    out = {"umax_rel_error_final": float(rel[-1]), "umax_rel_error_max": float(rel.max()),
           "t_final": float(t[-1])}
    if "amplitude" in diag and len(t) > 1:
        amp = np.asarray(diag["amplitude"], np.float64) / diag["amplitude"][0]
        rel_a = np.abs(amp / exact - 1.0)
        b_fit = float(np.polyfit(t, np.log(np.maximum(amp, 1e-300)), 1)[0])
        out.update({"amplitude_rel_error_final": float(rel_a[-1]), "amplitude_rel_error_max": float(rel_a.max()),
                    "decay_rate_fit": b_fit, "decay_rate_exact": -8 * math.pi**2 / re,
                    "decay_rate_rel_error": abs(b_fit / (-8 * math.pi**2 / re) - 1.0)})
    return out
