"""Hydrostatic tank (2D, Adami walls): pressure profile after settling against p = rho0 g (H - y).

    python experiments/validate_hydrostatic.py            # dx = H/20, H/30, H/40 to t = 1 s (~4-8 min)
    python experiments/validate_hydrostatic.py --quick    # dx = H/15, H/20 to t = 0.5 s
    python experiments/validate_hydrostatic.py --fixed-dt # the scene's fixed reference dt (time_step="fixed")

Scene defaults (``jsph/scenes/hydrostatic.py``): H = W = 1 m, c0 = 10 sqrt(2 g H), alpha = 0.05,
delta-SPH 0.1 (Fourtakas hydrostatic correction), initial density = exact Tait hydrostatic state.
Reference: ``../shared/reference/05_analytic/hydrostatic_tank_profile.csv`` (p/(rho g H) = 1 - y/H).
Measured in the last frame: the RMS and max of (p - rho0 g (H - y)) / (rho0 g H) over the fluid
(interior: 3 dx from the bottom and the surface; all: every fluid particle), the binned mean profile
against the CSV, the largest speed / sqrt(g H), and the mean pressure of the bottom particle row.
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


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument(
        "--n", type=int, nargs="+", default=None, help="particles over the depth (default 20 30 40)"
    )
    ap.add_argument("--t-end", type=float, default=None)
    ap.add_argument("--fixed-dt", action="store_true",
                    help='time_step="fixed": the scene\'s fixed reference dt')
    args = ap.parse_args(argv)
    import h5py

    import jsph
    from jsph.io.hdf5 import read_diagnostics, read_frame
    from jsph.reference import read

    ns = args.n or ([15, 20] if args.quick else [20, 30, 40])
    t_end = args.t_end or (0.5 if args.quick else 1.0)
    command = "python experiments/validate_hydrostatic.py " + " ".join(
        argv if argv is not None else sys.argv[1:]
    )
    ref = read("05_analytic/hydrostatic_tank_profile.csv")
    H = 1.0
    mode = "fixed" if args.fixed_dt else "adaptive"
    suffix = "_fixed" if args.fixed_dt else ""
    name = "hydrostatic_fixed_dt" if args.fixed_dt else "hydrostatic"
    results = []
    for n in ns:
        scene = jsph.make_scene("hydrostatic", dx=H / n, t_end=t_end, time_step=mode)
        s = vl.run(scene, "hydrostatic", f"n{n}{suffix}", n_frames=40)
        nf = scene.scheme.n_fluid
        fr = read_frame(s.h5_path, -1)
        # time average over the second half of the run: filters the acoustic oscillation
        # (period ~ 4 H / c0 = 0.09 s) that the last frame catches at a random phase
        with h5py.File(s.h5_path, "r") as f:
            late = f["time"][:] >= 0.5 * t_end
            p_avg = f["particles/pressure"][late, :nf].mean(axis=0)
            y_avg = f["particles/position"][late, :nf, 1].mean(axis=0)
        y, p, vel = fr["position"][:nf, 1], fr["pressure"][:nf], fr["velocity"][:nf]
        err = (p - RHO0 * G * (H - y)) / (RHO0 * G * H)
        dx = H / n
        interior = (y > 3 * dx) & (y < H - 3 * dx)
        bottom = y < y.min() + 0.5 * dx
        d = read_diagnostics(s.h5_path)
        err_avg = (p_avg - RHO0 * G * (H - y_avg)) / (RHO0 * G * H)
        int_avg = (y_avg > 3 * dx) & (y_avg < H - 3 * dx)
        results.append(
            {
                "n": n,
                "dx": dx,
                "particles": scene.particles.n,
                "steps": s.n_steps,
                "t": fr["time"],
                "rms_int": float(np.sqrt(np.mean(err[interior] ** 2))),
                "rms_avg": float(np.sqrt(np.mean(err_avg[int_avg] ** 2))),
                "max_avg": float(np.abs(err_avg).max()),
                "max_int": float(np.abs(err[interior]).max()),
                "rms_all": float(np.sqrt(np.mean(err**2))),
                "max_all": float(np.abs(err).max()),
                "bottom": float(err[bottom].mean()),
                "speed": float(np.linalg.norm(vel, axis=1).max() / math.sqrt(G * H)),
                "surface": float(y.max() + 0.5 * dx - H),
                "y": y,
                "p": p,
                "hist_t": d["time"],
                "hist_rms": d["pressure_rms_error"],
                "hist_speed": d["max_speed"],
            }
        )
    header = [
        "dx",
        "particles",
        "steps",
        "RMS err (interior)",
        "max err (interior)",
        "RMS err time-avg (interior)",
        "max err time-avg (all)",
        "RMS err (all)",
        "max err (all)",
        "mean err bottom row",
        "max speed / sqrt(gH)",
        "surface drift / H",
    ]
    rows = [
        [
            f"H/{r['n']}",
            r["particles"],
            r["steps"],
            r["rms_int"],
            r["max_int"],
            r["rms_avg"],
            r["max_avg"],
            r["rms_all"],
            r["max_all"],
            r["bottom"],
            r["speed"],
            r["surface"],
        ]
        for r in results
    ]
    if len(results) > 1:
        dxs = [r["dx"] for r in results]
        rows.append(
            ["order (fit)", "", ""]
            + [vl.fitted_order(dxs, [abs(row[k]) for row in rows]) for k in range(3, 10)]
            + ["", ""]
        )
    # binned profile of the finest run against the CSV
    fine = results[-1]
    edges = np.linspace(0, H, 11)
    prof = []
    for a, b in itertools.pairwise(edges):
        sel = (fine["y"] >= a) & (fine["y"] < b)
        yc = 0.5 * (a + b)
        prof.append(
            [
                yc,
                float(fine["p"][sel].mean() / (RHO0 * G * H)),
                float(np.interp(yc, ref["y_over_H"], ref["p_over_rho_g_H"])),
                float(np.mean(1 - fine["y"][sel] / H)),
            ]
        )
    text = "\n".join(
        [
            f"### Hydrostatic tank, H = W = 1 m, t = {t_end:g} s after start (initial state: exact Tait hydrostatic"
            + ("; fixed time step)" if args.fixed_dt else ")"),
            "",
            (
                "Errors are (p - rho0 g (H - y)) / (rho0 g H) per fluid particle in the last frame; 'time-avg': "
                "pressure and position of each particle averaged over the frames with t >= t_end / 2 first (the "
                "last frame alone catches the acoustic oscillation, period ~ 4 H / c0 = 0.09 s, at a random phase)."
            ),
            "",
            vl.md_table(header, rows),
            "",
            (
                f"Binned mean profile at dx = H/{fine['n']} (p / rho0 g H; 'exact at particles' averages 1 - y/H over the "
                "same particles, so the bin-centre interpolation of the CSV and the particle mean differ slightly):"
            ),
            "",
            vl.md_table(["y/H (bin centre)", "SPH", "CSV at bin centre", "exact at particles"], prof),
        ]
    )
    for row in rows:
        print(" | ".join(vl.fmt(c) for c in row))
    vl.write_table(name, text, command.strip())

    plt = vl.pyplot()
    fig, ax = plt.subplots(1, 2, figsize=(11, 4.2), dpi=110)
    ax[0].plot(ref["p_over_rho_g_H"], ref["y_over_H"], "k-", lw=2, label="exact (CSV)")
    for r in results:
        ax[0].plot(r["p"] / (RHO0 * G * H), r["y"] / H, ".", ms=1.5, label=f"SPH dx=H/{r['n']}")
    ax[0].set_xlabel("p / (rho0 g H)")
    ax[0].set_ylabel("y / H")
    ax[0].legend(fontsize=8, markerscale=6)
    ax[0].set_title(f"pressure at t = {t_end:g} s")
    for r in results:
        ax[1].semilogy(r["hist_t"][1:], r["hist_rms"][1:], "-", label=f"RMS p err, H/{r['n']}")
        ax[1].semilogy(
            r["hist_t"][1:],
            r["hist_speed"][1:] / math.sqrt(G * H),
            ":",
            label=f"max speed/sqrt(gH), H/{r['n']}",
        )
    ax[1].set_xlabel("t [s]")
    ax[1].legend(fontsize=7)
    ax[1].set_title("settling")
    fig.tight_layout()
    fig.savefig(vl.figure_path(name))
    print("wrote", vl.figure_path(name))


if __name__ == "__main__":
    main()
