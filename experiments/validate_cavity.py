"""Lid-driven cavity (2D, U = 1, L = 1) against Ghia, Ghia & Shin (1982): centre-line velocities.

    python experiments/validate_cavity.py                    # Re = 100 at dx = 1/25, 1/40, 1/50, t = 20 (~12 min)
    python experiments/validate_cavity.py --re 1000 --n 80 --t-end 40   # Re = 1000 (~20 min per run)
    python experiments/validate_cavity.py --quick            # Re = 100, dx = 1/20, 1/30, t = 10

Scene ``cavity`` (``jsph/scenes/cavity.py``): Adami walls, the lid a sliding wall block, continuity +
delta-SPH 0.1, Morris viscosity, consistent particle shifting with no background pressure, c0 = 10 U.
Measured at the last frame: u(0.5, y) at Ghia's 15 interior y and v(x, 0.5) at his 15 interior x
(Shepard-normalised kernel interpolation), max and RMS error in units of U (the issue's target: 2 %);
steadiness: the change of the fluid kinetic energy over the last quarter of the run.
Writes docs/tables/validation_cavity.md and docs/figures/validation_cavity.png (the Re of the run in both
names when Re != 100: validation_cavity_re1000.*).
"""

from __future__ import annotations

import argparse
import sys
import time

import numpy as np
import validate_lib as vl


def one(n: int, re: float, t_end: float):
    import jsph
    from jsph.io.hdf5 import read_diagnostics, read_frame
    from jsph.scenes.cavity import interpolate

    scene = jsph.make_scene("cavity", dx=1.0 / n, re=re, t_end=t_end)
    t0 = time.process_time()
    s = vl.run(scene, f"cavity_re{round(re)}", f"n{n}", n_frames=40)
    cpu = time.process_time() - t0
    d = read_diagnostics(s.h5_path)
    ke = d["kinetic_energy"]
    q = len(ke) * 3 // 4
    steady = float(abs(ke[-1] - ke[q]) / ke[-1])
    fr = read_frame(s.h5_path, -1)
    nf = scene.scheme.n_fluid
    y = np.linspace(0, 1, 101)
    u_line = interpolate(fr, nf, np.stack([np.full_like(y, 0.5), y], 1), scene.scheme.kernel)[:, 0]
    v_line = interpolate(fr, nf, np.stack([y, np.full_like(y, 0.5)], 1), scene.scheme.kernel)[:, 1]
    return {"n": n, "particles": scene.particles.n, "steps": s.n_steps, "cpu": cpu, "val": s.validation,
            "steady": steady, "y": y, "u": u_line, "v": v_line, "stopped": s.stopped}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--re", type=float, default=100.0)
    ap.add_argument("--n", type=int, nargs="+", default=None, help="particles per side (default 25 40 50)")
    ap.add_argument("--t-end", type=float, default=None)
    ap.add_argument("--quick", action="store_true")
    args = ap.parse_args(argv)
    ns = args.n or ([20, 30] if args.quick else [25, 40, 50])
    t_end = args.t_end or (10.0 if args.quick else 20.0)
    command = "python experiments/validate_cavity.py " + " ".join(argv if argv is not None else sys.argv[1:])
    results = [one(n, args.re, t_end) for n in ns]

    from jsph.reference import read
    from jsph.scenes.cavity import GHIA_U, GHIA_V

    col = f"Re{round(args.re)}"
    rows = []
    for r in results:
        v = r["val"]
        rows.append([f"1/{r['n']}", r["particles"], r["steps"], r["cpu"], v["u_centreline_max_error"],
                     v["u_centreline_rms_error"], v["v_centreline_max_error"], v["v_centreline_rms_error"],
                     v["u_centreline_max_error_last"], v["v_centreline_max_error_last"], r["steady"]])
        print(" | ".join(vl.fmt(c) for c in rows[-1]), flush=True)
    dxs = [1.0 / r["n"] for r in results]
    orders = ["order (fit)", "", "", ""] + [vl.fitted_order(dxs, [row[k] for row in rows]) for k in (4, 5, 6, 7)] + ["", "", ""]
    text = "\n".join([
        f"### Lid-driven cavity, Re = {args.re:g}, t = {t_end:g}: centre lines against Ghia et al. (1982)",
        "",
        ("Errors in units of the lid speed U at Ghia's interior points (15 on each line), of the profiles averaged"
         " over the frames of the last quarter of the run (``steady_centreline_errors``, 11 frames); 'last frame':"
         " the last frame alone. CPU: process time of the run (compilation included). 'KE change' ="
         " |E(t_end) - E(3/4 t_end)| / E(t_end) (steadiness)."),
        "",
        vl.md_table(["dx", "particles", "steps", "CPU s", "u(0.5, y) max err", "u rms err", "v(x, 0.5) max err",
                     "v rms err", "u max err (last frame)", "v max err (last frame)", "KE change"], rows + ([orders] if len(rows) > 2 else [])),
    ])
    suffix = "" if round(args.re) == 100 else f"_re{round(args.re)}"
    vl.write_table("cavity" + suffix, text, command.strip())

    gu, gv = read(GHIA_U), read(GHIA_V)
    plt = vl.pyplot()
    fig, ax = plt.subplots(1, 2, figsize=(10, 4.4), dpi=110)
    ax[0].plot(gu[col], gu["y"], "ks", mfc="none", label="Ghia et al. 1982")
    ax[1].plot(gv["x"], gv[col], "ks", mfc="none", label="Ghia et al. 1982")
    for r in results:
        ax[0].plot(r["u"], r["y"], "-", lw=1.2, label=f"jsph dx = 1/{r['n']}")
        ax[1].plot(r["y"], r["v"], "-", lw=1.2, label=f"jsph dx = 1/{r['n']}")
    ax[0].set_xlabel("u(0.5, y) / U")
    ax[0].set_ylabel("y / L")
    ax[1].set_xlabel("x / L")
    ax[1].set_ylabel("v(x, 0.5) / U")
    for a in ax:
        a.legend(fontsize=7)
        a.grid(alpha=0.3)
    fig.suptitle(f"Lid-driven cavity, Re = {args.re:g}, t = {t_end:g}")
    fig.tight_layout()
    fig.savefig(vl.figure_path("cavity" + suffix))
    print("wrote", vl.figure_path("cavity" + suffix))


if __name__ == "__main__":
    main()
