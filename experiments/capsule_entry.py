"""3D capsule water entry: peak accelerations vs the published SPH case, sound-speed sensitivity, uniform vs graded.

    python experiments/capsule_entry.py            # ~20 min on one core
    python experiments/capsule_entry.py --quick    # dx = 0.5 m only (~1 min)

Runs ``capsule_3d`` with ``setup=aquagpusph`` (3900 kg, 9.88 m/s, pitch -12 deg) at dx = 0.25 m with
c0 = 12 V and 20 V (the first impact of a blunt heat shield is a water-hammer pulse, p ~ rho c V: its
peak follows the artificial sound speed) and the seed's set-up (3300 kg, 9.5 m/s) uniform and graded 3.
Reports the hydrodynamic peak accelerations (vertical, horizontal in g; pitch in rad/s^2) against
5.9 g / 33.5 g / 168 rad/s^2 (``04_wedge_entry/apollo_capsule_aquagpusph_setup_and_peaks.txt``), the
CPU time (``time.process_time``) and particle count of each run, and the time per particle-step.
Writes docs/tables/capsule_3d.md and docs/figures/capsule_3d.png.
"""

from __future__ import annotations

import argparse
import sys
import time

import numpy as np
import validate_lib as vl


REUSE = False


def _run(tag, **options):
    import json
    import os

    import h5py

    import jsph
    from jsph.io.hdf5 import read_diagnostics

    scene = jsph.make_scene("capsule_3d", **options)
    path = os.path.join(vl.RUNS, "capsule_3d", tag, "capsule_3d.h5")
    if REUSE and os.path.exists(path):
        s = vl.previous_run(scene, "capsule_3d", tag)
        with h5py.File(path, "r") as f:
            cpu = float(json.loads(f.attrs["validation_cpu"])) if "validation_cpu" in f.attrs else s.wall_time
        s.compute_time = s.wall_time
    else:
        t0 = time.process_time()
        s = vl.run(scene, "capsule_3d", tag, n_frames=120)
        cpu = time.process_time() - t0
        with h5py.File(s.h5_path, "a") as f:
            f.attrs["validation_cpu"] = json.dumps(cpu)
    d = read_diagnostics(s.h5_path)
    mass = float([m for m in scene.motions if isinstance(m, jsph.integrator.RigidBodies)][0].initial.mass[0])
    az = d["body_force"][:, 0, 2] / (mass * 9.81)
    window = max(1, int(round(0.005 / (d["time"][1] - d["time"][0]))))  # 5 ms moving average (frames 1 ms apart)
    smooth = np.convolve(az, np.ones(window) / window, mode="same")
    return {"tag": tag, "n": scene.particles.n, "n_fluid": scene.scheme.n_fluid, "steps": s.n_steps, "cpu": cpu,
            "az_smooth_peak": float(smooth.max()),
            "us_per_pstep": 1e6 * s.compute_time / max(1, s.n_steps * scene.particles.n),
            "v": s.validation or {}, "t": d["time"], "az": az}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--reuse", action="store_true", help="take runs whose files exist from results/validation")
    args = ap.parse_args(argv)
    command = "python experiments/capsule_entry.py " + " ".join(argv if argv is not None else sys.argv[1:])
    dx = 0.5 if args.quick else 0.25
    global REUSE
    REUSE = args.reuse
    runs = [_run(f"aquagpusph_dx{dx}", setup="aquagpusph", dx=dx),
            _run(f"aquagpusph_dx{dx}_c20", setup="aquagpusph", dx=dx, c0_factor=20.0),
            _run(f"seed_dx{dx}", setup="seed", dx=dx)]
    if not args.quick:
        runs.append(_run(f"seed_dx{dx}_graded3", setup="seed", dx=dx, graded=3.0))
    head = ["run", "particles (fluid)", "steps", "CPU s", "us / particle-step", "a_z peak [g]", "a_z 5 ms avg peak [g]",
            "a_x peak [g]",
            "pitch acc. peak [rad/s^2]", "penetrated (max)"]
    rows = [[r["tag"], f"{r['n']} ({r['n_fluid']})", r["steps"], f"{r['cpu']:.0f}", f"{r['us_per_pstep']:.2f}",
             f"{r['v']['acc_z_g_peak']:.1f}", f"{r['az_smooth_peak']:.1f}", f"{r['v']['acc_x_g_peak']:.2f}", f"{r['v']['alpha_y_peak']:.0f}",
             r["v"]["n_penetrated_max"]] for r in runs]
    rows.append(["published SPH (AquaGPUSPH, 0.16 m)", "", "", "", "", "33.5", "", "5.9", "168", ""])
    text = vl.md_table(head, rows)
    print(text)
    _write(text, command)
    plt = vl.pyplot()
    fig, ax = plt.subplots(figsize=(6, 3.5))
    for r in runs:
        ax.plot(r["t"] * 1e3, r["az"], label=r["tag"])
    ax.axhline(33.5, color="k", ls="--", lw=1, label="published peak (33.5 g)")
    ax.set_xlabel("t [ms]")
    ax.set_ylabel("vertical hydrodynamic acceleration [g]")
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(vl.FIGURES + "/capsule_3d.png", dpi=110)
    return 0


def _write(text, command):
    import os

    path = os.path.join(vl.TABLES, "capsule_3d.md")
    with open(path, "w") as f:
        f.write(f"<!-- written by `{command}`; do not edit by hand -->\n{text}\n\nCommand: `{command}` "
                f"({vl.environment()}).\n")
    print("wrote", path)


if __name__ == "__main__":
    sys.exit(main())
