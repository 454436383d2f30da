"""Hydrostatic tank (2D, Adami walls): pressure profile and its start against p = rho0 g (H - y).

    python experiments/validate_hydrostatic.py            # dx = H/20, H/30, H/40 to t = 1 s, 3 variants each
    python experiments/validate_hydrostatic.py --quick    # dx = H/15, H/20 to t = 0.5 s
    python experiments/validate_hydrostatic.py --fixed-dt # the scene's fixed reference dt (time_step="fixed")

Scene defaults (``jsph/scenes/hydrostatic.py``): H = W = 1 m, c0 = 10 sqrt(2 g H), alpha = 0.05,
delta-SPH 0.1 (Fourtakas hydrostatic correction), the kernel-gradient corrected pressure term, Tait density of
p = rho0 g (H - y), then the quiet start (``jsph.run.settle``); every dx is also run without the correction and
with neither (the former scene) side by side.
Reference: ``../shared/reference/05_analytic/hydrostatic_tank_profile.csv`` (p/(rho g H) = 1 - y/H), and the
weakly compressible column of the same mass (dp/dy = -rho(p) g with the Tait EOS, ``compressible_profile``).
Measured: over every frame from t = 0 (50 per second) the worst interior RMS and the worst max over all fluid
particles of (p - rho0 g (H - y)) / (rho0 g H); in the second half of the run (time-averaged per particle)
the RMS, the max, the least-squares slope of p(y) against rho0 g and against the compressible column's slope
over the same interior, the bottom row's mean error; the largest speed / sqrt(g H).
Writes docs/tables/validation_hydrostatic.md and docs/figures/validation_hydrostatic.png
(``--fixed-dt``: validation_hydrostatic_fixed_dt.md / .png, runs in results/validation/hydrostatic/n*_fixed).
"""

from __future__ import annotations

import argparse
import itertools
import math
import sys

import numpy as np
import validate_lib as vl

G, RHO0 = 9.81, 1000.0
#: (quiet_start, gradient_correction) of each variant, and its label
VARIANTS = {"default": (True, True), "uncorrected": (True, False), "former": (False, False)}
LABELS = {"default": "corrected + quiet", "uncorrected": "uncorrected + quiet", "former": "former (neither)"}


def compressible_profile(y, mass_per_width, c0, gamma=7.0, H=1.0):
    """p(y) of the weakly compressible column at rest: dp/dy = -rho(p) g with the Tait EOS and the given mass
    per unit width. rho = rho0 (1 + (gamma - 1) g (S - y) / c0^2)^(1/(gamma - 1)) below the surface S, which is
    where the column holds that mass (bisection); p = rho0 c0^2 / gamma ((rho/rho0)^gamma - 1)."""

    def rho(z, S):
        return RHO0 * (1 + (gamma - 1) * G * np.maximum(S - z, 0.0) / c0**2) ** (1 / (gamma - 1))

    zs = np.linspace(0.0, 1.0, 4001)
    lo, hi = 0.9 * H, 1.1 * H
    for _ in range(60):
        S = 0.5 * (lo + hi)
        m = np.trapezoid(rho(zs * S, S), zs * S)
        lo, hi = (S, hi) if m < mass_per_width else (lo, S)
    r = rho(np.asarray(y), S)
    return RHO0 * c0**2 / gamma * ((r / RHO0) ** gamma - 1), S


def slope(y, p, sel):
    """Least-squares dp/dy over the rows ``sel``, in units of -rho0 g."""
    A = np.vstack([y[sel], np.ones(int(sel.sum()))]).T
    return float(np.linalg.lstsq(A, p[sel], rcond=None)[0][0] / (-RHO0 * G))


def run_one(n, t_end, mode, variant, suffix):
    import h5py

    import jsph
    from jsph.io.hdf5 import read_diagnostics

    H, dx = 1.0, 1.0 / n
    quiet, corrected = VARIANTS[variant]
    scene = jsph.make_scene("hydrostatic", dx=dx, t_end=t_end, time_step=mode, quiet_start=quiet,
                            gradient_correction=corrected)
    tag = f"n{n}{suffix}" + {"default": "", "uncorrected": "_uncorrected", "former": "_former"}[variant]
    s = vl.run(scene, "hydrostatic", tag, n_frames=int(round(50 * t_end)))
    nf = scene.scheme.n_fluid
    with h5py.File(s.h5_path, "r") as f:
        T = f["time"][:]
        P = f["particles/pressure"][:, :nf]
        Y = f["particles/position"][:, :nf, 1]
        V = f["particles/velocity"][:, :nf]
        mass = f["particles/mass"][0, :nf]
    err = (P - RHO0 * G * (H - Y)) / (RHO0 * G * H)
    interior = (Y > 3 * dx) & (Y < H - 3 * dx)
    rms_t = np.array([np.sqrt(np.mean(e[i] ** 2)) for e, i in zip(err, interior)])
    max_t = np.abs(err).max(axis=1)
    # time average over the second half of the run: filters the acoustic oscillation
    # (period ~ 4 H / c0 = 0.09 s) that the last frame catches at a random phase
    late = T >= 0.5 * t_end
    p_avg, y_avg = P[late].mean(axis=0), Y[late].mean(axis=0)
    e_avg = (p_avg - RHO0 * G * (H - y_avg)) / (RHO0 * G * H)
    int_avg = (y_avg > 3 * dx) & (y_avg < H - 3 * dx)
    c0 = float(np.asarray(scene.params.c0).max())
    p_wc, surface = compressible_profile(y_avg, float(mass.sum()) / 1.0, c0)  # per width: W = 1 m
    d = read_diagnostics(s.h5_path)
    return {
        "n": n, "dx": dx, "variant": variant, "quiet": variant == "default", "particles": scene.particles.n, "steps": s.n_steps,
        "worst_rms": float(rms_t.max()), "worst_max": float(max_t.max()),
        "rms_avg": float(np.sqrt(np.mean(e_avg[int_avg] ** 2))), "max_avg": float(np.abs(e_avg).max()),
        "slope": slope(y_avg, p_avg, int_avg) - 1, "slope_wc": slope(y_avg, p_avg, int_avg) / slope(y_avg, p_wc, int_avg) - 1,
        "wc_slope": slope(y_avg, p_wc, int_avg) - 1, "wc_surface": surface - H,
        "bottom": float(e_avg[y_avg < y_avg.min() + 0.5 * dx].mean()),
        "speed": float(np.linalg.norm(V[-1], axis=1).max() / math.sqrt(G * H)),
        "y": Y[-1], "p": P[-1], "t": T, "rms_t": rms_t, "max_t": max_t, "hist_speed": d["max_speed"],
    }


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--n", type=int, nargs="+", default=None, help="particles over the depth (default 20 30 40)")
    ap.add_argument("--t-end", type=float, default=None)
    ap.add_argument("--fixed-dt", action="store_true", help='time_step="fixed": the scene\'s fixed reference dt')
    args = ap.parse_args(argv)
    from jsph.reference import read

    ns = args.n or ([15, 20] if args.quick else [20, 30, 40])
    t_end = args.t_end or (0.5 if args.quick else 1.0)
    command = "python experiments/validate_hydrostatic.py " + " ".join(argv if argv is not None else sys.argv[1:])
    ref = read("05_analytic/hydrostatic_tank_profile.csv")
    H = 1.0
    mode = "fixed" if args.fixed_dt else "adaptive"
    suffix = "_fixed" if args.fixed_dt else ""
    name = "hydrostatic_fixed_dt" if args.fixed_dt else "hydrostatic"
    results = [run_one(n, t_end, mode, v, suffix) for n in ns for v in VARIANTS]
    header = ["dx", "scheme / start", "particles", "steps", "worst RMS err over the run (interior)",
              "worst max err over the run (all)", "RMS err time-avg (interior)", "max err time-avg (all)",
              "slope / (rho0 g) - 1", "slope / compressible slope - 1", "mean err bottom row",
              "max speed / sqrt(gH) (last frame)"]
    rows = [[f"H/{r['n']}", LABELS[r["variant"]], r["particles"], r["steps"], r["worst_rms"],
             r["worst_max"], r["rms_avg"], r["max_avg"], r["slope"], r["slope_wc"], r["bottom"], r["speed"]]
            for r in results]
    quiet = [r for r in results if r["quiet"]]
    if len(quiet) > 1:
        dxs = [r["dx"] for r in quiet]
        rows.append(["order (fit, default)", "", "", ""]
                    + [vl.fitted_order(dxs, [abs(r[k]) for r in quiet]) for k in
                       ("worst_rms", "worst_max", "rms_avg", "max_avg", "slope", "slope_wc", "bottom")] + [""])
    fine = quiet[-1]
    edges = np.linspace(0, H, 11)
    prof = []
    for a, b in itertools.pairwise(edges):
        sel = (fine["y"] >= a) & (fine["y"] < b)
        yc = 0.5 * (a + b)
        prof.append([yc, float(fine["p"][sel].mean() / (RHO0 * G * H)),
                     float(np.interp(yc, ref["y_over_H"], ref["p_over_rho_g_H"])), float(np.mean(1 - fine["y"][sel] / H))])
    text = "\n".join([
        f"### Hydrostatic tank, H = W = 1 m, t = {t_end:g} s: corrected pressure gradient and quiet start vs former"
        + (" (fixed time step)" if args.fixed_dt else ""),
        "",
        "Errors are (p - rho0 g (H - y)) / (rho0 g H) per fluid particle. 'worst ... over the run': the largest value "
        f"in any of the {int(round(50 * t_end))} frames from t = 0 (the start transient); 'time-avg': pressure and "
        "position of each particle averaged over the frames with t >= t_end / 2 (the last frame alone catches "
        "the acoustic oscillation, period ~ 4 H / c0 = 0.09 s, at a random phase). Slopes: least squares of the "
        "time-averaged p(y) over the interior (3 dx from the bottom and the surface), against rho0 g and against "
        "the same fit of the weakly compressible column of the same mass (dp/dy = -rho(p) g, Tait EOS: "
        f"{quiet[-1]['wc_slope']:+.4%} steeper than rho0 g, surface {quiet[-1]['wc_surface'] / H:+.2e} H from H). "
        "'corrected + quiet': the scene default (kernel-gradient corrected pressure term, quiet start ``jsph.run.settle``); "
        "'uncorrected + quiet': ``--set gradient_correction=false``; 'former': both off (the scene before session 9).",
        "",
        vl.md_table(header, rows),
        "",
        f"Binned mean profile at dx = H/{fine['n']}, scene default, last frame (p / rho0 g H; 'exact at particles' "
        "averages 1 - y/H over the same particles):",
        "",
        vl.md_table(["y/H (bin centre)", "SPH", "CSV at bin centre", "exact at particles"], prof),
    ])
    for row in rows:
        print(" | ".join(vl.fmt(c) for c in row))
    vl.write_table(name, text, command.strip())

    plt = vl.pyplot()
    fig, ax = plt.subplots(1, 2, figsize=(11, 4.2), dpi=110)
    ax[0].plot(ref["p_over_rho_g_H"], ref["y_over_H"], "k-", lw=2, label="exact (CSV)")
    for r in quiet:
        ax[0].plot(r["p"] / (RHO0 * G * H), r["y"] / H, ".", ms=1.5, label=f"SPH dx=H/{r['n']}")
    ax[0].set_xlabel("p / (rho0 g H)")
    ax[0].set_ylabel("y / H")
    ax[0].legend(fontsize=8, markerscale=6)
    ax[0].set_title(f"pressure at t = {t_end:g} s (default)")
    for r in results:
        if r["n"] != fine["n"]:
            continue
        if r["variant"] == "uncorrected":
            continue
        style = "-" if r["quiet"] else "--"
        label = "default (corrected, quiet start)" if r["quiet"] else "former"
        ax[1].semilogy(r["t"], r["max_t"], style, color="C3", label=f"max err (all), {label}")
        ax[1].semilogy(r["t"], r["rms_t"], style, color="C0", label=f"RMS err (interior), {label}")
    ax[1].axhline(0.005, color="k", lw=0.8, ls=":", label="0.5 %")
    ax[1].set_xlabel("t [s]")
    ax[1].set_ylabel("(p - rho0 g (H - y)) / rho0 g H")
    ax[1].legend(fontsize=7)
    ax[1].set_title(f"start transient, dx = H/{fine['n']}")
    fig.tight_layout()
    fig.savefig(vl.figure_path(name))
    print("wrote", vl.figure_path(name))


if __name__ == "__main__":
    main()
