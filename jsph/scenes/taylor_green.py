"""2D Taylor-Green vortex in the periodic unit box, Re = U L / nu = 100.

u = -U e^{bt} cos(2 pi x) sin(2 pi y), v = U e^{bt} sin(2 pi x) cos(2 pi y), b = -8 pi^2 / Re;
initial pressure p = -(rho U^2/4)(cos 4 pi x + cos 4 pi y) through the EOS (Tait, gamma = 7).
Scheme (defaults): continuity + delta-SPH (0.1), the pressure gradient in the DIFFERENCE form
(``physics.pressure.DifferencePressureGradient``: exact for a uniform pressure), the Laplacian-corrected
Morris viscosity and consistent particle shifting (the shift as a transport velocity with its ALE
corrections, Sun et al. 2019, ``physics/ale.py``) with NO background pressure. Why: any uniform part of the
pressure enters the symmetric (momentum-conserving) form as a zero-order error force on disordered particles
that turns the vortex's kinetic energy into noise. With p_b = rho U^2 the decay was 5-6 % too fast at every
resolution; with p_b = 0 the vortex's own pressure (+-rho U^2 / 2) still does it, and the decay error grew with
resolution and with c0 (0.1 / 0.25 / 1.0 % at dx = 1/25, 1/50, 1/100). The difference form removes that error
and the errors converge (docs/validation.md); the shift keeps the distribution regular.
``pressure=symmetric viscous_correction=false`` is the previous default, ``background_pressure=1 ale=false
delta=0 pressure=symmetric viscous_correction=false`` the former scheme.
Validation: max|u|(t) against U exp(-8 pi^2 t / Re) (``../shared/reference/05_analytic/
taylor_green_2d_Re100_decay.csv``). Default dx = 1/50 (2500 particles), t_end = 0.5.
"""

from __future__ import annotations

import dataclasses
import math
from typing import TYPE_CHECKING

import numpy as np

from ._options import Option, preflight, pressure_form_option, resolve_options

if TYPE_CHECKING:
    from ._scene import Scene

DESCRIPTION = "2D periodic Taylor-Green vortex, Re = 100; u_max decay vs exp(-8 pi^2 t/Re)"

OPTIONS = {
    "re": Option(100.0, float, "Reynolds number U L / nu", lambda v: 1 <= v <= 1e4, "1..1e4"),
    "c0": Option(10.0, float, "sound speed (U = 1)", lambda v: v >= 2, ">= 2"),
    "background_pressure": Option(0.0, float, "background pressure / (rho0 c0^2 / gamma) ... in units of rho U^2",
                                  lambda v: v >= 0, ">= 0"),
    "shifting": Option(True, bool, "particle shifting (Sun et al. 2017)"),
    "ale": Option(True, bool, "consistent shifting: the shift as a transport velocity with its ALE corrections "
                  "(Sun et al. 2019; physics/ale.py); false: the plain displacement after each step"),
    "alpha": Option(0.0, float, "artificial viscosity alpha", lambda v: 0 <= v <= 2, "0..2"),
    "delta": Option(0.1, float, "delta-SPH density diffusion coefficient (0 = off)", lambda v: 0 <= v <= 1, "0..1"),
    "pressure": pressure_form_option("difference"),
    "viscous_correction": Option(True, bool, "Laplacian-corrected Morris viscosity (s_i = d / tr B_i, "
                                 "physics.viscous_correction; it removes the plain operator's 1.35 % low lattice "
                                 "viscosity); false: the plain Morris operator"),
}

GAMMA = 7.0

#: scene options that give the earlier schemes (benchmarks and comparisons pin their workload with them):
#: the default of sessions 8-15 (symmetric pressure form, plain Morris viscosity), and the former scheme
#: (also a background pressure rho U^2, the plain shift, no delta-SPH: the workload of the peer benchmarks)
PREVIOUS_DEFAULT = {"pressure": "symmetric", "viscous_correction": False}
FORMER_SCHEME = {"background_pressure": 1.0, "ale": False, "delta": 0.0, **PREVIOUS_DEFAULT}


def build(**given) -> Scene:
    opts = resolve_options("taylor_green", OPTIONS, given)
    preflight("taylor_green", opts, [0.0, 0.0], [1.0, 1.0], opts["dx"] or 1.0 / 50, length=1.0,
              minimum=10)  # before the solver loads
    from ..physics import (ArtificialViscosity, Continuity, CorrectedLaminarViscosity, DensityDiffusion,
                           LaminarViscosity, ParticleShifting)
    from ..physics.ale import ale_shifting_terms
    from ..physics.pressure import PRESSURE_FORMS
    from ._analytic import KineticEnergyDecay
    from ._builder import SceneBuilder

    b = SceneBuilder("taylor_green", OPTIONS, given, dim=2, default_dx=1.0 / 50, description=DESCRIPTION)
    n_side = int(round(1.0 / b.dx))
    b.dx = 1.0 / n_side
    re, c0, U, rho0 = opts["re"], opts["c0"], 1.0, 1.0
    nu = U / re
    p_b = opts["background_pressure"] * rho0 * U**2
    b.material(rho0=rho0, c0=c0, gamma=GAMMA, nu=nu, background_pressure=p_b)
    # masses from the reference density (mass="reference"): sum m = rho0 * area exactly
    b.fluid([0.0, 0.0], [1.0, 1.0], velocity=lambda x: np.stack(exact_velocity(x, 0.0, re), 1), mass="reference",
            pressure=lambda x: -0.25 * rho0 * U**2 * (np.cos(4 * np.pi * x[:, 0]) + np.cos(4 * np.pi * x[:, 1])))
    b.domain([0.0, 0.0], [1.0, 1.0], periodic=(True, True))
    dt = b.stable_dt(u_ref=U)

    def diagnostics(frame):
        vel = frame["velocity"]
        vmax = float(np.max(np.linalg.norm(vel, axis=1)))
        return {"umax": vmax, "umax_exact": math.exp(-8 * math.pi**2 * frame["time"] / re),
                "amplitude": mode_amplitude(frame["position"], vel, frame["mass"])}

    def validate(path):
        from ..io.hdf5 import read_diagnostics

        return decay_errors(read_diagnostics(path), re)

    shift = (ale_shifting_terms() if opts["ale"] else (ParticleShifting(),)) if opts["shifting"] else ()
    loss = KineticEnergyDecay("kinetic-energy decay vs exp(-16 pi^2 t/Re)", b.n_fluid, float(re))
    viscosity = CorrectedLaminarViscosity() if opts["viscous_correction"] else LaminarViscosity()
    # no gravity: the Fourtakas correction is exactly zero, so it is not evaluated (same result to round-off;
    # a gravity set later with --param / with_params would run without it)
    diffusion = [DensityDiffusion(hydrostatic=False)] if opts["delta"] > 0 else []
    pressure = PRESSURE_FORMS[opts["pressure"]]()
    scene = b.build(t_end=0.5, dt=dt, alpha=opts["alpha"], shifting=U / c0, delta=opts["delta"],
                    terms=(Continuity(), *diffusion, pressure,
                           *([ArtificialViscosity()] if opts["alpha"] > 0 else []), viscosity, *shift),
                    diagnostics=diagnostics, validate=validate, analytic_loss=loss)
    from ._scene import DISORDER_SLACK  # the vortex disorders the lattice: K = 30, not 25 (no reallocation)

    return dataclasses.replace(scene, neighbor_slack=DISORDER_SLACK)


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
