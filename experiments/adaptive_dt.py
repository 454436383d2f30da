"""Adaptive vs fixed time step on the 2D dam break: which runs survive a faster sound speed, a stronger
gravity, a stiffer fluid.

    python experiments/adaptive_dt.py              # dx = a/10, 2 x 7 runs to the default t_end (~4-5 min)
    python experiments/adaptive_dt.py --n 15       # finer
    python experiments/adaptive_dt.py --reuse      # table + figure from the last runs' records

The scene ``jsph.make_scene("dam_break", dx=a/n)`` runs to its default t_end (T = t sqrt(2 g / a) = 3.2)
with ``jsph.simulate(..., progress=False, png=False)``, once with ``time_step="fixed"`` (the scene's
reference dt = 0.25 h / (c0 + sqrt(2 g 2a)), computed at set-up for the scene's own c0) and once with
``time_step="adaptive"`` (dt = min of the acoustic 0.25 h / (c + |v|), viscous, force 0.25 sqrt(h / |a|)
limits, every step), for
  (a) ``scene.with_params(c0=k c0)``, k = 1, 2, 4, 8: the fixed dt stays that of the original c0, so its
      acoustic CFL number grows to ~0.25 k;
  (b) ``scene.with_params(gravity=[0, -k 9.81])``, k = 1, 5, 25: faster flow, larger accelerations and
      (c0 unchanged) a Mach number sqrt(k) times higher;
  (c) the scene option ``c0_factor=40`` (``jsph run dam_break --set c0_factor=40``): the fixed dt is
      computed from it at set-up, so both modes should run.
Per run: finished or stopped (``summary.stopped``), steps, dt: the time-step control's step at each
output frame (HDF5 ``/diagnostics/dt``; the step that reaches a frame time is shortened to land on it,
the recorded dt is the control's step before that), its minimum and median over the frames, and the
largest step taken (``summary.dt_max``), the largest density deviation, process CPU time and wall time
of ``simulate`` (compilation included), and the surge-front error against Martin & Moyce (primary
digitisation, T <= 3; for the gravity runs T = t sqrt(2 k g / a), i.e. Froude scaling).
Writes docs/tables/adaptive_dt.md and docs/figures/adaptive_dt.png; runs and records in
results/adaptive_dt/ (git-ignored).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import re
import sys
import time

import numpy as np
import validate_lib as vl

A = 0.05715
G = 9.81
RUNS = os.path.join(vl.ROOT, "results", "adaptive_dt")
RECORDS = os.path.join(RUNS, "records.json")
MODES = ("fixed", "adaptive")
N_FRAMES = 64


def cases():
    """(tag, label, make_scene options, with_params builder or None, gravity factor)."""
    out = []
    for k in (1, 2, 4, 8):
        label = "baseline (c0 x 1 = gravity x 1)" if k == 1 else f"c0 x {k}"
        out.append((f"c0x{k}", label, {}, ("c0", k), 1.0))
    for k in (5, 25):
        out.append((f"gx{k}", f"gravity x {k}", {}, ("gravity", k), float(k)))
    out.append(("c0f40", "c0_factor=40", {"c0_factor": 40.0}, None, 1.0))
    return out


def build(n: int, mode: str, opts: dict, change):
    import jsph

    # the study's scheme: the standard one (delta-SPH + alpha 0.02), the dam break's default until session 17
    scene = jsph.make_scene("dam_break", dx=A / n, time_step=mode, **{"scheme": "standard", **opts})
    if change is None:
        return scene
    what, k = change
    if what == "c0":
        return scene.with_params(c0=k * np.asarray(scene.params.c0))
    return scene.with_params(gravity=[0.0, -k * G])


def one(n: int, tag: str, mode: str, opts: dict, change, g_factor: float) -> dict:
    import jsph

    scene = build(n, mode, opts, change)
    out = os.path.join(RUNS, f"n{n}", f"{tag}_{mode}")
    c0, w0 = time.process_time(), time.perf_counter()
    s = jsph.simulate(scene, out=out, progress=False, png=False, n_frames=N_FRAMES)
    cpu, wall = time.process_time() - c0, time.perf_counter() - w0
    rec = {
        "tag": tag, "mode": mode, "n": n, "h5_path": os.path.relpath(s.h5_path, vl.ROOT),
        "particles": scene.particles.n, "fluid": scene.scheme.n_fluid, "t_end": scene.t_end,
        "stopped": s.stopped, "steps": int(s.n_steps), "dt_scene": float(scene.dt),
        "dt_summary_min": s.dt_min, "dt_summary_max": s.dt_max, "cpu_s": cpu, "wall_s": wall,
        "compute_s": s.compute_time, "c0": float(np.asarray(scene.params.c0).ravel()[0]),
        "g_factor": g_factor,
    }
    rec.update(derive(rec))
    status = "finished" if s.stopped is None else f"STOPPED: {s.stopped}"
    print(f"  [{tag} {mode}] {rec['steps']} steps to t = {rec['t_reached']:.4g} / {scene.t_end:.4g}, "
          f"dt median {rec['dt_median']:.3g} min {rec['dt_min']:.3g}, {cpu:.0f} s CPU, {wall:.0f} s wall; "
          f"{status}", flush=True)
    return rec


def derive(rec: dict) -> dict:
    """From the run's HDF5 file: time/step/dt of every frame, the min and median of the control dt over the
    frames after the first, the largest density deviation |rho/rho0 - 1| of the fluid, and the surge-front
    error (primary digitisation, T <= 3; T = t sqrt(2 k g / a)) if the frames reach T = 3."""
    import h5py

    from jsph.io.hdf5 import read_diagnostics
    from jsph.scenes.dam_break import RHO0, surge_front_error

    path = os.path.join(vl.ROOT, rec["h5_path"])
    d = read_diagnostics(path)
    t, step = np.asarray(d["time"], float), np.asarray(d["step"], float)
    with h5py.File(path, "r") as f:
        rho = f["particles/density"][: t.size, : rec["fluid"]]
    dt_ctrl = np.asarray(d["dt"], float)[1:]
    out = {
        "time": t.tolist(), "step": step.tolist(), "dt_frames": np.asarray(d["dt"], float).tolist(),
        "t_reached": float(t[-1]), "rho_dev_max": float(np.max(np.abs(rho / RHO0 - 1.0))),
        "dt_min": float(dt_ctrl.min()) if dt_ctrl.size else float("nan"),
        "dt_median": float(np.median(dt_ctrl)) if dt_ctrl.size else float("nan"),
    }
    m = re.search(r"blow-up at step (\d+) \(t = ([0-9.eE+-]+)\)", rec["stopped"] or "")
    if m:
        out["blowup_step"], out["blowup_t"] = int(m.group(1)), float(m.group(2))
    T = t * math.sqrt(2 * rec["g_factor"] * G / A)
    if T[-1] >= 3.0:
        err = surge_front_error(T, np.asarray(d["front_Z_over_a"], float), t_max=3.0)
        out["front_mean_rel_error"] = float(err["front_mean_rel_error"])
        out["front_max_rel_error"] = float(err["front_max_rel_error"])
    return out


def table(records: list, n: int, command: str) -> str:
    header = ["case", "time step", "result", "steps", "t reached", "dt median [s]", "dt min [s]",
              "dt max [s]", "max abs(rho/rho0 - 1)", "CPU [s]", "wall [s]", "front mean abs err",
              "front max abs err"]
    labels = {tag: label for tag, label, *_ in cases()}
    rows = []
    for r in records:
        if r["stopped"] is None:
            result = "finished"
        elif "blowup_step" in r:
            result = f"stopped at step {r['blowup_step']}, t = {r['blowup_t']:.3g} s"
        else:
            result = "stopped"
        rows.append([labels.get(r["tag"], r["tag"]), r["mode"], result, r["steps"], f"{r['t_reached']:.4g}",
                     r["dt_median"], r["dt_min"], r["dt_summary_max"], r["rho_dev_max"], round(r["cpu_s"]),
                     round(r["wall_s"]), r.get("front_mean_rel_error"), r.get("front_max_rel_error")])
    r0 = records[0]
    per = r0["t_end"] / N_FRAMES / r0["dt_scene"]
    stops = [f"- {labels.get(r['tag'], r['tag'])}, {r['mode']}: {r['stopped'].split('; frames')[0]}"
             for r in records if r["stopped"]]
    return "\n".join([
        f"<!-- written by `{command}`; do not edit by hand -->",
        f"### Adaptive vs fixed time step, 2D dam break, dx = a/{n} ({r0['particles']} particles, "
        f"{r0['fluid']} fluid), t_end = {r0['t_end']:.4g} s",
        "",
        f"Fixed dt = the scene's reference step {r0['dt_scene']:.4g} s (0.25 h / (c0 + sqrt(2 g 2a)) for the "
        "scene's own c0; `with_params(c0=k c0)` keeps that of the original c0, so its acoustic CFL number "
        f"is ~0.25 k; `c0_factor=40` computes it from the new c0). {N_FRAMES} output frames. "
        "'dt median/min': "
        "the time-step control's dt at the output frames (`/diagnostics/dt`, frames after the first). The "
        "step that reaches a frame time is shortened to end there, so a fixed-dt run takes more than "
        f"t_end / dt steps (an output interval of {per:.3g} dt takes {math.ceil(per - 1e-9)} steps). "
        "'dt max': the largest step taken (`summary.dt_max`). rho: over all fluid particles and "
        "frames. CPU: process CPU time of `simulate`, compilation included where the run compiled its step "
        "(the first run and the `c0_factor=40` scenes; the `with_params` variants reuse the compiled step). "
        "Front: (Z_SPH - Z_exp) / Z_exp against "
        "Martin & Moyce (primary digitisation, T <= 3; gravity x k runs at T = t sqrt(2 k g / a), Froude "
        "scaling), wherever the frames reach T = 3.",
        "",
        vl.md_table(header, rows),
        "",
        *(["Why the stopped runs stopped:", "", *stops, ""] if stops else []),
        f"Command: `{command}` ({vl.environment()}).",
        "",
    ])


def _frame_dt(r):
    """(time, control dt) at the frames after the first."""
    return np.asarray(r["time"])[1:], np.asarray(r["dt_frames"])[1:]


def figure(records: list, n: int):
    plt = vl.pyplot()
    panels = [("sound speed c0 x k (with_params)", ["c0x1", "c0x2", "c0x4", "c0x8"]),
              ("gravity x k (with_params), c0_factor = 40", ["c0x1", "gx5", "gx25", "c0f40"])]
    labels = {tag: label.split(" (")[0] for tag, label, *_ in cases()}
    fig, axes = plt.subplots(1, 2, figsize=(12, 5.6), dpi=110, sharey=True)
    for ax, (title, tags) in zip(axes, panels):
        for i, tag in enumerate(tags):
            color = f"C{i}"
            for r in (r for r in records if r["tag"] == tag):
                style = "-" if r["mode"] == "adaptive" else "--"
                t_stop = r.get("blowup_t", r["t_reached"])
                end = "finished" if r["stopped"] is None else f"stopped t = {t_stop:.3g} s"
                tt, dt = _frame_dt(r)
                lab = f"{labels[tag]}, {r['mode']}: {r['steps']} steps, {end}"
                if tt.size:
                    ax.plot(tt, dt, style, color=color, label=lab)
                if r["stopped"] is not None:
                    y = dt[-1] if dt.size else r["dt_scene"]
                    ax.plot([r.get("blowup_t", r["t_reached"])], [y], "x", color=color, ms=10, mew=2,
                            label=None if tt.size else lab)
        ax.set_title(f"dam break a/{n}: {title}", fontsize=10)
        ax.set_xlabel("t [s]")
        ax.set_yscale("log")
        ax.legend(fontsize=6.5, loc="upper center", bbox_to_anchor=(0.5, -0.14), ncol=2)
    axes[0].set_ylabel("dt [s] (time-step control, /diagnostics/dt)")
    fig.suptitle("dashed: fixed dt (the scene's reference step), solid: adaptive; "
                 "x: run stopped (blow-up check)",
                 fontsize=9)
    fig.tight_layout()
    path = os.path.join(vl.FIGURES, "adaptive_dt.png")
    os.makedirs(vl.FIGURES, exist_ok=True)
    fig.savefig(path)
    print("wrote", os.path.relpath(path, vl.ROOT))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=10, help="particles across the column (default 10)")
    ap.add_argument("--reuse", action="store_true",
                    help="table and figure from the last runs (records + HDF5)")
    args = ap.parse_args(argv)
    command = "python experiments/adaptive_dt.py " + " ".join(argv if argv is not None else sys.argv[1:])
    command = command.strip().replace(" --reuse", "")
    if args.reuse:
        with open(RECORDS) as f:
            records = json.load(f)[str(args.n)]
        for r in records:
            run_dir = os.path.join("results", "adaptive_dt", f"n{r['n']}", f"{r['tag']}_{r['mode']}")
            r.setdefault("h5_path", os.path.join(run_dir, "dam_break.h5"))
            r.update(derive(r))
    else:
        records = []
        for tag, _label, opts, change, g_factor in cases():
            for mode in MODES:
                records.append(one(args.n, tag, mode, opts, change, g_factor))
                _save(args.n, records)
    _save(args.n, records)
    text = table(records, args.n, command)
    path = os.path.join(vl.TABLES, "adaptive_dt.md")
    with open(path, "w") as f:
        f.write(text)
    print(text)
    print("wrote", os.path.relpath(path, vl.ROOT))
    figure(records, args.n)


def _save(n: int, records: list):
    os.makedirs(RUNS, exist_ok=True)
    old = {}
    if os.path.exists(RECORDS):
        with open(RECORDS) as f:
            old = json.load(f)
    old[str(n)] = records
    with open(RECORDS, "w") as f:
        json.dump(old, f)


if __name__ == "__main__":
    main()
