"""Start-up plane Poiseuille flow (Morris, Fox & Zhu 1997 parameters) against the series solution.

    python experiments/validate_poiseuille.py             # dx = L/20, L/30, L/40 to t = 1 s (steady) (~3-6 min)
    python experiments/validate_poiseuille.py --quick     # dx = L/16, L/24 to t = 0.25 s

nu = 1e-6 m^2/s, L = 1e-3 m, F = 2e-4 m/s^2 -> u_max = 2.5e-5 m/s (Re = 0.0125), Adami no-slip
walls, Morris laminar viscosity (the scene's default: Laplacian-corrected, ``physics.viscous_correction``;
and the plain operator, ``viscous_correction=false``, side by side), c0 = 10 u_max. Reference profiles:
``../shared/reference/05_analytic/poiseuille_startup_morris1997_params.csv`` (series, 2000 terms)
at t = 0.0225, 0.045, 0.1125, 0.225, 1 s. The scene's own 200-term series (``series``) is first
checked against the CSV; the SPH error at each output time is max_i |u_i - u(y_i, t)| / u_max and
the RMS over particles.
Writes docs/tables/validation_poiseuille.md and docs/figures/validation_poiseuille.png.
"""

from __future__ import annotations

import argparse
import sys

import numpy as np
import validate_lib as vl

T_REF = (0.0225, 0.045, 0.1125, 0.225, 1.0)
#: the two viscous operators: scene option viscous_correction
OPERATORS = (("corrected", True), ("plain", False))


def _frame_errors(P, path, nf) -> dict:
    """Per reference time: max and RMS of |u - series| / u_max at the nearest frame, and the profile."""
    import h5py

    per_t = {}
    with h5py.File(path, "r") as f:
        times = f["time"][:]
        for t in T_REF:
            if t > times[-1] + 1e-9:
                continue
            k = int(np.argmin(np.abs(times - t)))
            y = f["particles/position"][k][:nf, 1]
            u = f["particles/velocity"][k][:nf, 0]
            e = u - P.series(y, times[k])
            per_t[t] = {"t_frame": float(times[k]), "max": float(np.abs(e).max() / P.U_MAX),
                        "rms": float(np.sqrt(np.mean(e**2)) / P.U_MAX), "y": y, "u": u}
    return per_t


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument(
        "--n", type=int, nargs="+", default=None, help="particles across the channel (default 20 30 40)"
    )
    ap.add_argument("--t-end", type=float, default=None)
    args = ap.parse_args(argv)
    import jsph
    from jsph.reference import read
    from jsph.scenes import poiseuille as P

    ns = args.n or ([16, 24] if args.quick else [20, 30, 40])
    t_end = args.t_end or (0.25 if args.quick else 1.0)
    command = "python experiments/validate_poiseuille.py " + " ".join(
        argv if argv is not None else sys.argv[1:]
    )
    ref = read(P.REFERENCE)
    # 1. the scene's series against the published-parameter CSV
    series_err = 0.0
    for t in T_REF:
        sel = ref["t_s"] == t
        series_err = max(
            series_err, float(np.max(np.abs(P.series(ref["y_m"][sel], t) - ref["u_m_per_s"][sel])))
        )
    print(f"scene series vs CSV: max |du| / u_max = {series_err / P.U_MAX:.2e}")

    results = []
    for n in ns:
        for op, corrected in OPERATORS:
            scene = jsph.make_scene("poiseuille", dx=P.L / n, t_end=t_end, viscous_correction=corrected)
            # frames every 0.0225 s / 4 so that every reference time is within dt/2 of a frame
            n_frames = int(np.ceil(t_end / (0.0225 / 4)))
            s = vl.run(scene, "poiseuille", f"n{n}_{op}", n_frames=n_frames)
            results.append({"n": n, "op": op, "dx": P.L / n, "particles": scene.particles.n, "steps": s.n_steps,
                            "per_t": _frame_errors(P, s.h5_path, scene.scheme.n_fluid)})

    ts = [t for t in T_REF if t <= t_end]
    header = ["dx", "viscosity", "particles", "steps"] + [f"max err t={t:g}" for t in ts] + [f"rms err t={t:g}" for t in ts]
    rows = []
    for op, _ in OPERATORS:
        mine = [r for r in results if r["op"] == op]
        block = [[f"L/{r['n']}", op, r["particles"], r["steps"]] + [r["per_t"][t]["max"] for t in ts]
                 + [r["per_t"][t]["rms"] for t in ts] for r in mine]
        if len(mine) > 1:
            dxs = [r["dx"] for r in mine]
            block.append(["order (fit)", op, "", ""]
                         + [vl.fitted_order(dxs, [row[4 + i] for row in block]) for i in range(len(header) - 4)])
        rows += block
    text = "\n".join(
        [
            "### Start-up Poiseuille flow (Morris et al. 1997 parameters)",
            "",
            (
                "Errors |u_SPH - u_series| / u_max over all fluid particles (u_max = 2.5e-5 m/s), at the output frame "
                "nearest each reference time (the series is evaluated at that frame's own time). viscosity: `corrected` = "
                "the scene's default (Laplacian-corrected Morris operator, `physics.viscous_correction`), `plain` = "
                "`viscous_correction=false` (Morris et al. 1997 as published)."
            ),
            "",
            vl.md_table(header, rows),
            "",
            f"The scene's 200-term series agrees with the reference CSV to {series_err / P.U_MAX:.1e} u_max.",
        ]
    )
    for row in rows:
        print(" | ".join(vl.fmt(c) for c in row))
    vl.write_table("poiseuille", text, command.strip())

    plt = vl.pyplot()
    shown = [r for r in results if r["op"] == "corrected"]
    fig, axes = plt.subplots(1, len(shown), figsize=(4.5 * len(shown), 4), dpi=110, squeeze=False)
    for ax, r in zip(axes[0], shown):
        for t in T_REF:
            if t not in r["per_t"]:
                continue
            sel = ref["t_s"] == t
            ax.plot(ref["u_m_per_s"][sel] / P.U_MAX, ref["y_m"][sel] / P.L, "k-", lw=1)
            q = r["per_t"][t]
            ax.plot(q["u"] / P.U_MAX, q["y"] / P.L, ".", ms=2, label=f"t = {t:g} s")
        ax.set_xlabel("u / u_max")
        ax.set_ylabel("y / L")
        ax.set_title(f"dx = L/{r['n']}, corrected (lines: series)")
        ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(vl.figure_path("poiseuille"))
    print("wrote", vl.figure_path("poiseuille"))


if __name__ == "__main__":
    main()
