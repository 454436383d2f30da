"""Start-up plane Couette flow (Morris, Fox & Zhu 1997) against the series solution.

    python experiments/validate_couette.py             # dx = L/20, L/30, L/40 to t = 1 s (steady)
    python experiments/validate_couette.py --quick     # dx = L/16, L/24 to t = 0.25 s
    python experiments/validate_couette.py --reuse     # table + figure from the last runs' files

nu = 1e-6 m^2/s, L = 1e-3 m, top plate sliding at v0 = 2.5e-5 m/s from t = 0 (Re = 0.025; the v0 of
Morris et al. was not verified, see ``jsph/scenes/couette.py``), Adami no-slip walls, Morris laminar
viscosity (the scene's default: Laplacian-corrected, ``physics.viscous_correction``; and the plain operator,
``viscous_correction=false``, side by side), c0 = 10 v0. Reference profiles: ``../shared/reference/05_analytic/
couette_startup_morris1997_params.csv`` (series, 20000 terms) at t = 0.0225, 0.045, 0.1125, 0.225, 1 s.
The scene's series (``series``) is first checked against the CSV. Frames are written every 0.0025 s, so a
frame lands on each reference time; the SPH error there is max_i |u_i - u(y_i, t)| / v0 and the RMS over
the fluid particles. A second error column scores the same frames against the series with the
viscosity nu_eff = c nu that the plain Morris operator has on the lattice at h = 1.23 dx (c = 0.9865 = d / tr B,
``physics/viscous_correction.py``): if that removes the plain operator's error, the error is the operator's;
and the viscosity factor nu_SPH / nu whose series fits each start-up frame best (least squares).
Writes docs/tables/validation_couette.md and docs/figures/validation_couette.png.
"""

from __future__ import annotations

import argparse
import sys

import numpy as np
import validate_lib as vl

T_REF = (0.0225, 0.045, 0.1125, 0.225, 1.0)
FRAME_DT = 0.0025  # every reference time is a whole number of frames
NU_EFF = (
    0.9865  # the plain Morris operator's Laplacian of y^2 / 2 on the lattice at h = 1.23 dx (tr B / d)
)
#: the two viscous operators: scene option viscous_correction
OPERATORS = (("corrected", True), ("plain", False))


def _series_nu(C, y, t, factor):
    """The scene's series with viscosity factor * nu (the series depends on nu t only)."""
    return C.series(y, t * factor)


def _fitted_nu(C, y, u, t) -> float:
    """The factor c in [0.9, 1.1] minimising the RMS of u - series(y, t; c nu) (NaN at steady state, where the
    profile does not depend on nu)."""
    from scipy.optimize import minimize_scalar

    if t >= 0.5:
        return float("nan")
    r = minimize_scalar(
        lambda c: float(np.mean((u - _series_nu(C, y, t, c)) ** 2)),
        bounds=(0.9, 1.1),
        method="bounded",
        options={"xatol": 1e-6},
    )
    return float(r.x)


def _frame_errors(C, path, nf) -> dict:
    """Per reference time: the frame's errors against the series (nu and nu_eff), signed mean, worst y, fit."""
    import h5py

    per_t = {}
    with h5py.File(path, "r") as f:
        times = f["time"][:]
        for t in T_REF:
            if t > times[-1] * (1 + 1e-6):  # float32 frame times
                continue
            k = int(np.argmin(np.abs(times - t)))
            y = f["particles/position"][k][:nf, 1]
            u = f["particles/velocity"][k][:nf, 0]
            e = (u - C.series(y, float(times[k]))) / C.V0
            e_eff = (u - _series_nu(C, y, float(times[k]), NU_EFF)) / C.V0
            per_t[t] = {
                "t_frame": float(times[k]),
                "max": float(np.abs(e).max()),
                "rms": float(np.sqrt(np.mean(e**2))),
                "max_eff": float(np.abs(e_eff).max()),
                "signed": float(e.mean()),
                "y_worst": float(y[np.argmax(np.abs(e))] / C.L),
                "nu_fit": _fitted_nu(C, y, u, float(times[k])),
                "y": y,
                "u": u,
            }
    return per_t


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument(
        "--n", type=int, nargs="+", default=None, help="particles across the channel (default 20 30 40)"
    )
    ap.add_argument("--t-end", type=float, default=None)
    ap.add_argument("--reuse", action="store_true", help="rebuild table and figure from the last runs' files")
    args = ap.parse_args(argv)
    import jsph
    from jsph.reference import read
    from jsph.scenes import couette as C

    ns = args.n or ([16, 24] if args.quick else [20, 30, 40])
    t_end = args.t_end or (0.25 if args.quick else 1.0)
    command = "python experiments/validate_couette.py " + " ".join(argv if argv is not None else sys.argv[1:])
    ref = read(C.REFERENCE)
    # 1. the scene's series against the reference CSV (20000 terms)
    series_err = 0.0
    for t in T_REF:
        sel = ref["t_s"] == t
        series_err = max(
            series_err, float(np.max(np.abs(C.series(ref["y_m"][sel], t) - ref["u_m_per_s"][sel])))
        )
    print(f"scene series vs CSV: max |du| / v0 = {series_err / C.V0:.2e}")

    results = []
    for n in ns:
        for op, corrected in OPERATORS:
            scene = jsph.make_scene("couette", dx=C.L / n, t_end=t_end, viscous_correction=corrected)
            tag = f"n{n}_{op}"  # the operator in the run name (--reuse must not mix them)
            if args.reuse:
                s = vl.previous_run(scene, "couette", tag)
            else:
                s = vl.run(scene, "couette", tag, n_frames=round(t_end / FRAME_DT))
            results.append({"n": n, "op": op, "dx": C.L / n, "particles": scene.particles.n, "steps": s.n_steps,
                            "per_t": _frame_errors(C, s.h5_path, scene.scheme.n_fluid)})
            print(f"  L/{n} {op}: frames at " + ", ".join(f"{q['t_frame']:.6g}" for q in results[-1]["per_t"].values()))

    ts = [t for t in T_REF if t <= t_end + 1e-9]
    header = (
        ["dx", "viscosity", "particles", "steps"] + [f"max err t={t:g}" for t in ts] + [f"rms err t={t:g}" for t in ts]
    )
    rows = []
    for op, _ in OPERATORS:
        mine = [r for r in results if r["op"] == op]
        block = [
            [f"L/{r['n']}", op, r["particles"], r["steps"]]
            + [r["per_t"][t]["max"] for t in ts]
            + [r["per_t"][t]["rms"] for t in ts]
            for r in mine
        ]
        if len(mine) > 1:
            dxs = [r["dx"] for r in mine]
            block.append(
                ["order (fit)", op, "", ""]
                + [vl.fitted_order(dxs, [row[4 + i] for row in block]) for i in range(len(header) - 4)]
            )
        rows += block
    # what the plain operator's lattice viscosity alone does: series(nu_eff) - series(nu) on a fine grid of y
    y_fine = np.linspace(0.0, C.L, 2001)
    floor = {t: (_series_nu(C, y_fine, t, NU_EFF) - C.series(y_fine, t)) / C.V0 for t in ts}
    rows.append(
        [f"{NU_EFF} nu alone", "", "", ""]
        + [float(np.abs(floor[t]).max()) for t in ts]
        + [float(np.sqrt(np.mean(floor[t] ** 2))) for t in ts]
    )
    t_start = [t for t in ts if t < 0.5]
    header2 = (
        ["dx", "viscosity"]
        + [f"max err (nu_eff) t={t:g}" for t in ts]
        + [f"mean signed err t={t:g}" for t in ts]
        + [f"fitted nu/nu t={t:g}" for t in t_start]
        + [f"y/L of max err t={t:g}" for t in ts]
    )
    rows2 = [
        [f"L/{r['n']}", r["op"]]
        + [r["per_t"][t]["max_eff"] for t in ts]
        + [r["per_t"][t]["signed"] for t in ts]
        + [r["per_t"][t]["nu_fit"] for t in t_start]
        + [r["per_t"][t]["y_worst"] for t in ts]
        for r in results
    ]
    text = "\n".join(
        [
            "### Start-up Couette flow (Morris et al. 1997)",
            "",
            (
                "Errors |u_SPH - u_series| / v0 over all fluid particles (v0 = 2.5e-5 m/s, the top plate's speed), in "
                f"the frame at each reference time (frames every {FRAME_DT:g} s; the series at the frame's own time). "
                "viscosity: `corrected` = the scene's default (Laplacian-corrected Morris operator, "
                "`physics.viscous_correction`), `plain` = `viscous_correction=false` (Morris et al. 1997 as published)."
            ),
            "",
            vl.md_table(header, rows),
            "",
            (
                f"Last row: |series(nu_eff) - series(nu)| / v0 over 0 <= y <= L with nu_eff = {NU_EFF} nu, the error "
                "a scheme with the plain Morris operator's lattice viscosity (tr B / d at h = 1.23 dx) would have at "
                "any dx (RMS over a uniform y grid)."
            ),
            "",
            (
                f"The same frames against the series with nu_eff = {NU_EFF} nu, the mean signed error "
                "(u_SPH - u_series) / v0, the viscosity factor whose series fits each start-up frame best (least "
                "squares over the fluid particles), and where the largest error sits:"
            ),
            "",
            vl.md_table(header2, rows2),
            "",
            f"The scene's series agrees with the reference CSV (20000 terms) to {series_err / C.V0:.1e} v0.",
        ]
    )
    for row in rows + rows2:
        print(" | ".join(vl.fmt(c) for c in row))
    vl.write_table("couette", text, command.strip())

    plt = vl.pyplot()
    shown = [r for r in results if r["op"] == "corrected"]
    fig, axes = plt.subplots(
        1, len(shown) + 1, figsize=(4.2 * (len(shown) + 1), 4), dpi=110, squeeze=False
    )
    for ax, r in zip(axes[0], shown):
        for t in ts:
            sel = ref["t_s"] == t
            ax.plot(ref["u_m_per_s"][sel] / C.V0, ref["y_m"][sel] / C.L, "k-", lw=1)
            q = r["per_t"][t]
            ax.plot(q["u"] / C.V0, q["y"] / C.L, ".", ms=2, label=f"t = {t:g} s")
        ax.set_xlabel("u / v0")
        ax.set_ylabel("y / L")
        ax.set_title(f"dx = L/{r['n']}, corrected (lines: series)")
        ax.legend(fontsize=7)
    ax = axes[0][-1]
    plain = [r for r in results if r["op"] == "plain"]
    h = [r["dx"] / C.L for r in shown]
    for t in ts:
        (line,) = ax.loglog(h, [r["per_t"][t]["max"] for r in shown], "o-", label=f"t = {t:g} s")
        ax.loglog(h, [r["per_t"][t]["max"] for r in plain], "s--", ms=3, color=line.get_color())
    ax.axhline(0.01, color="k", ls=":", lw=1, label="target 1 % of v0")
    ax.set_xlabel("dx / L")
    ax.set_ylabel("max |u - series| / v0")
    ax.set_title("convergence (solid: corrected, dashed: plain)")
    ax.set_ylim(3e-5, 2e-2)
    ax.legend(fontsize=6, ncol=2, loc="lower right")
    fig.tight_layout()
    fig.savefig(vl.figure_path("couette"))
    print("wrote", vl.figure_path("couette"))


if __name__ == "__main__":
    main()
