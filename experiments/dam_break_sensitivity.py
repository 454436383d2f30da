"""What sets the dam-break front speed: one change at a time against Martin & Moyce (1952).

    taskset -c 1 python experiments/dam_break_sensitivity.py          # dx = a/25, T <= 3.2 (~12 min CPU)
    taskset -c 1 python experiments/dam_break_sensitivity.py --n 15   # coarser (~5 min)

The scene ``dam_break`` (a = 2.25 in, column a x 2a, tank 5a) with ``scheme=standard`` (the default before
session 17; the Riemann-based default is one more row, Zhang, Hu & Adams 2017, ``physics/riemann.py``):
artificial viscosity alpha = 0.02 with the no-slip ghost velocity of the walls, delta-SPH 0.1, c0 = 10 sqrt(2 g 2a), cubic
spline at h = 1.23 dx, no shifting, and one change at a time: the viscosity model and magnitude (alpha,
the laminar viscosity of water nu = 1e-6 m^2/s with or without alpha), the walls' friction (free-slip
ghost velocity), the free-surface treatment and particle regularity (the consistent shift of Sun et al.
2019 with the delta+-SPH free-surface rule, ``physics/free_surface.py``), compressibility (c0 x 2), the
density diffusion (delta off) and the kernel (Wendland C2). Measured: the mean signed front error against
both digitisations for T <= 3 (> 0: the SPH front leads), and the late-stage front speed dZ/dT fitted over
2 <= T <= 3 against the experiment's (primary: the two points at T = 2.0 and 2.55; alternative
digitisation: the least-squares slope of its points in the same window); and the release delay tau (in T)
that minimises the mean |error| against the primary digitisation when the SPH curve is delayed by tau
(Z_SPH(T - tau)), with the mean |error| that remains against both digitisations: a fit, not a model of the
experiment's release. CPU time on the pinned core (``--reuse``: rebuild the table from the last runs).
Writes docs/tables/validation_dam_break_sensitivity.md.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import sys
import time

import numpy as np
import validate_lib as vl

A = 0.05715


def _variant(name: str, n: int):
    import equinox as eqx

    import jsph
    from jsph.physics import (
        ArtificialViscosity,
        Continuity,
        DensityDiffusion,
        LaminarViscosity,
        PressureGradient,
    )
    from jsph.physics.ale import ale_shifting_terms
    from jsph.scheme import wcsph_stages

    opts = {"dx": A / n, "scheme": "riemann" if name == RIEMANN else "standard"}
    opts.update({"alpha 0": {"alpha": 0.0}, "alpha 0.05": {"alpha": 0.05}, "alpha 0.1": {"alpha": 0.1},
                 "c0 x 2": {"c0_factor": 20.0}, "delta off": {"delta": 0.0},
                 "Wendland C2": {"kernel": "wendland"}}.get(name, {}))
    scene = jsph.make_scene("dam_break", **opts)
    laminar = name in ("+ water viscosity", "water viscosity, alpha 0")
    shift = name == "consistent shift + free-surface rule"
    if laminar or shift:
        alpha = 0.0 if name == "water viscosity, alpha 0" else 0.02
        terms = (Continuity(), DensityDiffusion(), PressureGradient(),
                 *([ArtificialViscosity()] if alpha > 0 else []), *([LaminarViscosity()] if laminar else []),
                 *(ale_shifting_terms(free_surface=True) if shift else ()))
        scene = dataclasses.replace(scene, scheme=eqx.tree_at(lambda s: s.stages, scene.scheme, wcsph_stages(terms)))
        if laminar:
            scene = scene.with_params(viscosity=[1e-3], alpha=alpha)  # mu = rho nu, nu = 1e-6 m^2/s
        if shift:
            scene = scene.with_params(shifting=1.0 / 10.0)  # Ma = U_ref / c0 = 1 / c0_factor
    if name == "free-slip walls":
        scene = dataclasses.replace(scene, scheme=dataclasses.replace(scene.scheme, wall_bc="free_slip"))
    return scene


RIEMANN = "Riemann scheme (the default since session 17)"
VARIANTS = ("baseline", RIEMANN, "alpha 0", "alpha 0.05", "alpha 0.1", "+ water viscosity", "water viscosity, alpha 0",
            "free-slip walls", "consistent shift + free-surface rule", "c0 x 2", "delta off", "Wendland C2")


def _late_speed(T, Z, lo=2.0, hi=3.0):
    sel = (T >= lo) & (T <= hi)
    return float(np.polyfit(T[sel], Z[sel], 1)[0]) if sel.sum() >= 2 else float("nan")


def _delay_fit(T, Z, T_ref, Z_ref, T_alt, Z_alt, t_max=3.0):
    """(tau, mean |err| primary, mean |err| alt) for the delay tau in [0, 0.6] (T units) best on the primary."""
    def err(tau, Tr, Zr):
        sel = Tr <= t_max
        return float(np.mean(np.abs(np.interp(Tr[sel] - tau, T, Z) / Zr[sel] - 1)))

    taus = np.linspace(0.0, 0.6, 601)
    best = taus[int(np.argmin([err(t, T_ref, Z_ref) for t in taus]))]
    return float(best), err(best, T_ref, Z_ref), err(best, T_alt, Z_alt)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=25, help="particles across the column width a (default 25)")
    ap.add_argument("--only", nargs="+", default=None, help="run these variants only")
    ap.add_argument("--reuse", action="store_true", help="read the last runs instead of running")
    args = ap.parse_args(argv)
    from jsph.io.hdf5 import read_diagnostics
    from jsph.scenes.dam_break import reference_front, surge_front_error

    T_p, Z_p = reference_front("primary")
    T_a, Z_a = reference_front("alt")
    speed_p = float((Z_p[3] - Z_p[2]) / (T_p[3] - T_p[2]))  # T = 2.0 -> 2.55, the window's two points
    speed_a = _late_speed(T_a, Z_a)
    rows = [["experiment (primary / alt digitisation)", "", "", "", "", f"{speed_p:.3f} / {speed_a:.3f}", "", "",
             "", ""]]
    for name in args.only or VARIANTS:
        scene = _variant(name, args.n)
        tag = f"n{args.n}_" + name.replace(" ", "_").replace(",", "").replace("+", "plus")
        t0 = time.process_time()
        if args.reuse:
            s = vl.previous_run(scene, "dam_break_sensitivity", tag)
            cpu = float("nan")
        else:
            s = vl.run(scene, "dam_break_sensitivity", tag, n_frames=64)
            cpu = time.process_time() - t0
        d = read_diagnostics(s.h5_path)
        T, Z = np.asarray(d["T"]), np.asarray(d["front_Z_over_a"])
        e = surge_front_error(T, Z, t_max=3.0)
        v = _late_speed(T, Z)
        tau, res_p, res_a = _delay_fit(T, Z, T_p, Z_p, T_a, Z_a)
        tau_ms = tau / math.sqrt(2 * 9.81 / A) * 1e3
        rows.append([name, s.n_steps, "" if math.isnan(cpu) else f"{cpu:.0f}", f"{e['front_mean_signed_rel_error']:+.2%}",
                     f"{e['front_mean_signed_rel_error_alt']:+.2%}", f"{v:.3f}",
                     f"{v / speed_p - 1:+.1%}", f"{v / speed_a - 1:+.1%}", f"{tau:.3f} ({tau_ms:.1f} ms)",
                     f"{res_p:.2%} / {res_a:.2%}"])
        print(" | ".join(str(c) for c in rows[-1]), flush=True)
    header = ["variant", "steps", "CPU [s]", "front lead (primary)", "front lead (alt)", "late speed dZ/dT, 2 <= T <= 3",
              "vs primary", "vs alt", "best delay tau (primary)", "mean abs err after tau (primary / alt)"]
    text = "\n".join([f"### Dam-break front: one change at a time (dx = a/{args.n}, T <= 3)", "",
                      "Front lead: the mean signed relative error (Z_SPH - Z_exp) / Z_exp at the experiment's "
                      "times T <= 3 (> 0: SPH ahead). Late speed: the least-squares slope of Z/a against T = t "
                      "sqrt(2 g / a) over 2 <= T <= 3 (the primary digitisation has two points there).", "",
                      vl.md_table(header, rows)])
    vl.write_table("dam_break_sensitivity", text, "python experiments/dam_break_sensitivity.py "
                   + " ".join(argv if argv is not None else sys.argv[1:]))


if __name__ == "__main__":
    main()
