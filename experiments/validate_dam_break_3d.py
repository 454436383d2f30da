"""3D dam break with obstacle (SPHERIC benchmark 2, Kleefsman et al. 2005): water heights H1-H4.

    python experiments/validate_dam_break_3d.py                 # coarse default dx = 0.06 m to t = 1.2 s
    python experiments/validate_dam_break_3d.py --t-end 0.8     # shorter
    python experiments/validate_dam_break_3d.py --dx 0.05       # finer (slower: N ~ 1/dx^3)
    python experiments/validate_dam_break_3d.py --reuse         # table + figure from the last run's file

Scene defaults (``jsph/scenes/dam_break_3d.py``): tank 3.22 x 1 x 0.8 m (open top), column
1.228 x 1 x 0.55 m at x = 3.22, box obstacle 0.16 x 0.40 x 0.161 m centred at x = 0.72, y = 0.5,
Adami dummy walls, c0 = 10 sqrt(2 g 0.55), alpha = 0.05, delta-SPH 0.1. The default resolution
(0.06 m: 9 particles over the column height, ~2.9k fluid particles) is far too coarse for a
quantitative match; this script says how far it is.
Reference: MARIN experiment, ``../shared/reference/03_dam_break/
kleefsman_2005_spheric2_water_heights_H1_H4_20ms.csv`` (gauges at x = 0.496, 0.992, 1.488, 2.638 m).
Measured per gauge over t <= t_end: mean |H_SPH - H_exp| (m) and relative to the column height
0.55 m, the arrival time of the water (first time H > 0.02 m) and the maximum height.
Writes docs/tables/validation_dam_break_3d.md and docs/figures/validation_dam_break_3d.png.
"""

from __future__ import annotations

import argparse
import sys

import numpy as np
import validate_lib as vl

H0 = 0.55
WET = 0.02


def arrival(t, h, level=WET):
    k = np.flatnonzero(np.asarray(h) > level)
    return float(t[k[0]]) if k.size else float("nan")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--dx", type=float, default=0.06)
    ap.add_argument("--t-end", type=float, default=1.2)
    ap.add_argument("--frames", type=int, default=60)
    ap.add_argument("--reuse", action="store_true", help="rebuild table and figure from the last run's file")
    args = ap.parse_args(argv)
    import jsph
    from jsph.io.hdf5 import read_diagnostics
    from jsph.reference import read
    from jsph.scenes.dam_break_3d import GAUGES, REFERENCE, height_errors

    command = "python experiments/validate_dam_break_3d.py " + " ".join(
        argv if argv is not None else sys.argv[1:]
    )
    scene = jsph.make_scene("dam_break_3d", dx=args.dx, t_end=args.t_end)
    tag = f"dx{args.dx:g}"
    if args.reuse:
        s = vl.previous_run(scene, "dam_break_3d", tag)
    else:
        s = vl.run(scene, "dam_break_3d", tag, n_frames=args.frames)
    d = read_diagnostics(s.h5_path)
    ref = read(REFERENCE)
    t_ref = ref["t_s"]
    sel = t_ref <= d["time"][-1] + 1e-9
    errs = height_errors(d)
    rows = []
    for name, xg in GAUGES.items():
        col = next(k for k in ref if k.startswith(name + "_"))
        h_exp = ref[col][sel]
        h_sim = np.interp(t_ref[sel], d["time"], d[name])
        mae = errs[f"{name}_mean_abs_error_m"]
        rows.append(
            [
                name,
                xg,
                mae,
                mae / H0,
                arrival(t_ref[sel], h_exp) if h_exp[0] < WET else "wet at t=0",
                arrival(d["time"], d[name]) if d[name][0] < WET else "wet at t=0",
                float(h_exp.max()),
                float(h_sim.max()),
                float(h_exp[-1]),
                float(h_sim[-1]),
            ]
        )
    header = [
        "gauge",
        "x [m]",
        "mean abs err [m]",
        "/ 0.55 m",
        "arrival exp [s]",
        "arrival SPH [s]",
        "max H exp [m]",
        "max H SPH [m]",
        f"H exp t={d['time'][-1]:.2f}",
        f"H SPH t={d['time'][-1]:.2f}",
    ]
    text = "\n".join(
        [
            f"### 3D dam break with obstacle (SPHERIC 2), dx = {args.dx:g} m, t <= {d['time'][-1]:.3g} s",
            "",
            (
                f"{scene.particles.n} particles ({scene.scheme.n_fluid} fluid), {s.n_steps} steps, "
                f"{s.wall_time:.0f} s wall ({s.particle_steps_per_s / 1e6:.3f} M particle-steps/s). Heights: top of the "
                f"fluid within 1.5 dx of the gauge (x_g, y = 0.5) + dx/2; arrival: first time H > {WET} m. "
                "Experiment sampled every 20 ms."
            ),
            "",
            vl.md_table(header, rows),
        ]
        + (["", f"STOPPED: {s.stopped}"] if s.stopped else [])
    )
    for row in rows:
        print(" | ".join(vl.fmt(c) for c in row))
    vl.write_table("dam_break_3d", text, command.strip())

    plt = vl.pyplot()
    fig, axes = plt.subplots(2, 2, figsize=(10, 6.5), dpi=110, sharex=True)
    for ax, (name, xg) in zip(axes.ravel(), GAUGES.items()):
        col = next(k for k in ref if k.startswith(name + "_"))
        ax.plot(t_ref, ref[col], "k-", lw=1, label="MARIN experiment")
        ax.plot(d["time"], d[name], "o-", ms=2, label=f"jsph dx={args.dx:g} m")
        ax.set_xlim(0, max(args.t_end, 0.1) * 1.05)
        ax.set_title(f"{name} (x = {xg} m)")
        ax.set_ylabel("H [m]")
        ax.legend(fontsize=7)
    for ax in axes[-1]:
        ax.set_xlabel("t [s]")
    fig.tight_layout()
    fig.savefig(vl.figure_path("dam_break_3d"))
    print("wrote", vl.figure_path("dam_break_3d"))


if __name__ == "__main__":
    main()
