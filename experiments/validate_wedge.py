"""Wedge water entry: free-fall wedge vs the Yettou et al. (2006) experiment, constant-speed wedge vs theory.

    python experiments/validate_wedge.py            # full set (~40-60 min on one core)
    python experiments/validate_wedge.py --quick    # coarse resolutions only (~5 min)

1. ``wedge_drop`` (1.2 m, 25 deg, 94 kg, 5.05 m/s, vertical motion only): the wedge's downward speed
   against the digitised experiment (``04_wedge_entry/yettou2006_freefall_wedge_velocity_digitised_sun2015.csv``)
   over 0..40 ms, at dx = 0.02, 0.01, 0.005 m (uniform) and graded 3 (dx_min 0.01 and 0.005): mean/max
   relative error, the CPU time of each run (one process, ``time.process_time``), and the error of each
   run's speed history against the finest uniform run (speed vs accuracy).
2. ``wedge_entry`` (constant speed V = 5 m/s): the force coefficient C = F tan^2(beta) / (rho V^3 t)
   between 20 % and 90 % of the chine-wetting time, against von Karman (pi) and Wagner (pi^3/4), for
   deadrise 10/20/30/45 deg at dx = 0.01 m; at 30 deg also dx = 0.02 and 0.005 (convergence), and the
   peak wedge pressure coefficient P_max / (rho V^2) against the similarity solution (3.45 at 30 deg,
   ``wedge_similarity_cp_max_jain2022_table1.csv``, a check only: SPH wall pressures are kernel averages).
Writes docs/tables/validation_wedge.md and docs/figures/validation_wedge.png.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import time

import numpy as np
import validate_lib as vl


REUSE = False


def _run(name: str, tag: str, **options):
    import json

    import h5py

    import jsph
    from jsph.scenes._wedge import wedge_series

    scene = jsph.make_scene(name, **options)
    path = os.path.join(vl.RUNS, f"wedge/{name}", tag, f"{name}.h5")
    if REUSE and os.path.exists(path):
        s = vl.previous_run(scene, f"wedge/{name}", tag)
        with h5py.File(path, "r") as f:
            # runs of an older script recorded the wall time only (pinned to one core: ~ the CPU time)
            cpu = float(json.loads(f.attrs["validation_cpu"])) if "validation_cpu" in f.attrs else s.wall_time
    else:
        t0 = time.process_time()
        s = vl.run(scene, f"wedge/{name}", tag, n_frames=80)
        cpu = time.process_time() - t0
        with h5py.File(s.h5_path, "a") as f:
            f.attrs["validation_cpu"] = json.dumps(cpu)
    series = wedge_series(s.h5_path)
    return {"tag": tag, "n": scene.particles.n, "n_fluid": scene.scheme.n_fluid, "steps": s.n_steps, "cpu": cpu,
            "stopped": s.stopped, "validation": s.validation or {}, "series": series, "options": options}


def _cp_table():
    import os as _os

    from jsph.reference import reference_dir

    path = _os.path.join(reference_dir(), "04_wedge_entry/wedge_similarity_cp_max_jain2022_table1.csv")
    rows = [ln.split(",") for ln in open(path).read().splitlines() if ln and not ln.startswith("#")]
    head = rows[0]
    return {float(r[0]): dict(zip(head[1:], map(float, r[1:]))) for r in rows[1:]}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--reuse", action="store_true", help="take runs whose files exist from results/validation/wedge")
    args = ap.parse_args(argv)
    global REUSE
    REUSE = args.reuse
    command = "python experiments/validate_wedge.py " + " ".join(argv if argv is not None else sys.argv[1:])
    from jsph.scenes.wedge_drop import reference_velocity, velocity_error
    from jsph.scenes.wedge_entry import chine_time, force_coefficient

    drops = ([("dx 0.04", 0.04, 1.0), ("dx 0.02", 0.02, 1.0), ("graded 3, dx_min 0.02", 0.02, 3.0)] if args.quick
             else [("dx 0.02", 0.02, 1.0), ("dx 0.01", 0.01, 1.0), ("dx 0.005", 0.005, 1.0),
                   ("graded 3, dx_min 0.01", 0.01, 3.0), ("graded 3, dx_min 0.005", 0.005, 3.0)])
    # graded models use the balanced ADT (the cell lists size their cells for the largest h: 9x the
    # candidates of the fine particles at graded 3)
    drop = [_run("wedge_drop", tag.replace(" ", "_").replace(",", "") + ("_adt" if g > 1 else ""), dx=dx, graded=g,
                 **({"nnps": "adt"} if g > 1 else {})) for tag, dx, g in drops]
    for r, (tag, _, _) in zip(drop, drops):
        r["label"] = tag
    finest = min((r for r in drop if r["options"]["graded"] == 1.0), key=lambda r: r["options"]["dx"])
    t_f, v_f = finest["series"]["time"], -finest["series"]["velocity"][:, 1]
    for r in drop:
        t, v = r["series"]["time"], -r["series"]["velocity"][:, 1]
        r["vs_finest"] = float(np.max(np.abs(np.interp(t_f, t, v) - v_f)) / 5.05)
        r["err"] = velocity_error(t, v)

    betas = [30.0] if args.quick else [10.0, 20.0, 30.0, 45.0]
    dx_entry = 0.02 if args.quick else 0.01
    entry = [_run("wedge_entry", f"beta{int(b)}_dx{dx_entry}", beta=b, dx=dx_entry) for b in betas]
    conv = [_run("wedge_entry", f"beta30_dx{dx}", beta=30.0, dx=dx) for dx in ((0.04,) if args.quick else (0.02, 0.005))]
    cp_ref = _cp_table()
    for r in entry + conv:
        b, V = r["options"]["beta"], 5.0
        tc = chine_time(1.2, b, V)
        s = r["series"]
        c = force_coefficient(s["time"], s["force"][:, 1], b, V)
        sel = (s["time"] >= 0.2 * tc) & (s["time"] <= 0.9 * tc)
        r["C"] = float(np.mean(c[sel])) if sel.any() else float("nan")
        r["C_spread"] = float(np.std(c[sel]) / np.mean(c[sel])) if sel.sum() > 1 else float("nan")
        r["cp_max"] = float(np.max(s["cp_max"][sel])) if sel.any() else float("nan")
        r["cp_ref"] = cp_ref.get(b, {}).get("EIM", float("nan"))
        r["C_series"] = (s["time"], c)

    _write(drop, entry, conv, command, reference_velocity())
    return 0


def _write(drop, entry, conv, command, ref):
    lines = ["### Free-fall wedge (Yettou et al. 2006): downward speed vs the experiment, 0-40 ms", "",
             "| model | particles (fluid) | steps | CPU s | mean err | max err | max dev. from finest uniform "
             "(/ V0) | penetrated (max) |", "|---|---|---|---|---|---|---|---|"]
    for r in drop:
        e = r["err"]
        pen = r["validation"].get("n_penetrated_max", "")
        lines.append(f"| {r['label']} | {r['n']} ({r['n_fluid']}) | {r['steps']} | {r['cpu']:.0f} | "
                     f"{100 * e['velocity_mean_rel_error']:.2f} % | {100 * e['velocity_max_rel_error']:.2f} % | "
                     f"{100 * r['vs_finest']:.2f} % | {pen} |")
    lines += ["", "### Constant-speed wedge (V = 5 m/s): force coefficient C = F tan^2(beta) / (rho V^3 t)", "",
              "von Karman C = pi = 3.142, Wagner C = pi^3/4 = 7.752 (docs/water_entry.md); C averaged over "
              "0.2-0.9 of the chine-wetting time; spread = std/mean over that window (self-similarity: 0).", "",
              "| beta | dx | particles | CPU s | C | spread | Cp_max SPH | Cp_max similarity (EIM) |",
              "|---|---|---|---|---|---|---|---|"]
    for r in sorted(entry + conv, key=lambda r: (r["options"]["beta"], -r["options"]["dx"])):
        lines.append(f"| {r['options']['beta']:.0f} | {r['options']['dx']} | {r['n']} | {r['cpu']:.0f} | "
                     f"{r['C']:.3f} | {100 * r['C_spread']:.1f} % | {r['cp_max']:.2f} | {r['cp_ref']:.2f} |")
    print("\n".join(lines))
    vl.write_table("wedge", "\n".join(lines), command)
    _figure(drop, entry + conv, ref)


def _figure(drop, entry, ref):
    plt = vl.pyplot()
    fig, (a, b) = plt.subplots(1, 2, figsize=(11, 4))
    a.plot(ref[0] * 1e3, ref[1], "ko", ms=3, label="Yettou et al. 2006 (exp.)")
    for r in drop:
        s = r["series"]
        a.plot(s["time"] * 1e3, -s["velocity"][:, 1], label=r["label"])
    a.set_xlabel("t [ms]")
    a.set_ylabel("wedge speed [m/s]")
    a.set_title("free-fall wedge (25 deg, 94 kg)")
    a.legend(fontsize=7)
    for r in entry:
        t, c = r["C_series"]
        b.plot(t * 1e3, c, label=f"beta {r['options']['beta']:.0f}, dx {r['options']['dx']}")
    b.axhline(math.pi, color="k", ls="--", lw=1, label="von Karman")
    b.axhline(math.pi**3 / 4, color="k", ls=":", lw=1, label="Wagner")
    b.set_ylim(0, 10)
    b.set_xlabel("t [ms]")
    b.set_ylabel("F tan^2 beta / (rho V^3 t)")
    b.set_title("constant-speed wedge, V = 5 m/s")
    b.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(vl.figure_path("wedge"), dpi=110)


if __name__ == "__main__":
    sys.exit(main())
