"""Water entry: uniform vs graded (variable / constant h) models -- loads, speed vs accuracy, stability.

Run every command pinned to one core (``taskset -c 0``): CPU times are ``time.process_time`` of this
process around each run (compilation, frame output and HDF5 writes included, as in validate_wedge.py).
Runs are cached under ``results/validation/entry/<scene>/<tag>/`` (git-ignored); ``--reuse`` takes a run
whose file exists instead of running it again (and, for ``wedge_drop`` / ``wedge_entry``, the runs of
``experiments/validate_wedge.py`` under ``results/validation/wedge/`` with their recorded CPU times, and for
``capsule_3d`` dx 0.25 the ``seed_dx0.25`` run of ``experiments/capsule_entry.py``).
``--quick`` runs tiny settings (coarse dx, short t_end) into ``results/validation/entry_quick/`` and
writes its tables / figures with a ``_quick`` suffix (a smoke test of the script, < 2 min).

Models: ``uniform`` (graded = 1); ``graded+var-h``: graded = 3 (dx_min in the impact zone, 3 dx_min far
from it, ``_wedge.py``), h_mode = fixed (h_i = 1.23 dx_i), nnps = adt; ``graded+const-h``: the same
particles with one h = 1.23 x the mean fluid spacing (h_mode = constant, the seed's counter-example),
nnps = adt.

    taskset -c 0 python experiments/entry_study.py asymmetric [--quick] [--reuse]          # ~4 min CPU
        wedge_asymmetric (free 3-DOF heeled wedge, default options, 0-40 ms) at dx(_min) = 0.01 m, the
        three models. Writes docs/tables/entry_asymmetric.{md,csv} (particles, steps, CPU s, CPU ratio
        vs uniform, peak |Fx|, peak Fy, peak |torque| and their differences from the uniform run,
        n_penetrated max, blow-up), docs/figures/entry_asymmetric_loads.png (Fx, Fy, torque),
        docs/figures/entry_asymmetric_motion.png (roll, drift, vertical velocity),
        docs/figures/entry_asymmetric_surface.png (fluid coloured by pressure at 10, 20, 40 ms).
    taskset -c 0 python experiments/entry_study.py speed_accuracy [--quick] [--reuse] [--capsule]
        # ~11 min CPU with --reuse after validate_wedge.py and `asymmetric` (else ~40 min); --capsule: +5 min
        wedge_drop, wedge_entry (beta 30, V = 5 m/s) and wedge_asymmetric: uniform at dx = 0.02, 0.01,
        0.005 m and the graded models at dx_min 0.01 (and 0.005 where listed in LEVELS). Error: relative L2
        of the history q(t) against the finest uniform run (dx = 0.005), over the frames 0..t_end
        (40 ms), e = ||q - q_ref||_2 / ||q_ref||_2 with q interpolated at the reference's frame times;
        q = the wedge's vertical velocity (wedge_drop, wedge_asymmetric) or vertical force (wedge_entry).
        "Ratio at equal accuracy": the uniform model's CPU time at the graded run's error E, interpolated
        log-log between the two uniform runs (dx 0.02, 0.01) whose errors bracket E (extrapolated along
        that segment, and marked so, when E is outside it); ratio = t_graded / t_uniform(E).
        ``--capsule`` adds capsule_3d (setup seed; uniform dx 0.5, 1/3, 0.25 m, graded at dx_min 1/3 m; error of
        the vertical velocity against uniform dx 0.25, 0-120 ms): coarse (D/dx = 10..20).
        Writes docs/tables/entry_speed_accuracy.{md,csv}, docs/figures/entry_speed_accuracy.png.
    taskset -c 0 python experiments/entry_study.py stability [--quick] [--reuse]           # ~16 min CPU
        wedge_entry (beta 30, prescribed constant speed) at V = 2.5, 5, 10, 20 m/s x dx(_min) = 0.04,
        0.02, 0.01 m x the three models, run until the wedge has moved DEPTH = 0.1 m (t_end = DEPTH / V,
        30 frames), water depth 1.12 m (a whole number of rows at every dx; the scene's 1.1 m is not at 0.04),
        sound speed c0 = 100 m/s at every V (Mach 0.025 .. 0.2; see C0). Per run: blow-up (the run summary's stopped reason and its time), max n_penetrated,
        * pressure noise: rms over fluid particles of (p_i - <p>_i) / (rho0 V^2), <p>_i the Shepard
          average sum_j V_j p_j W(r_ij, h_ij) / sum_j V_j W(r_ij, h_ij) over fluid particles j (i
          included), cubic spline, h_ij = (h_i + h_j)/2, V_j = m_j / rho_j; mean over the last 3 frames
          written (smooth fields such as the hydrostatic gradient cancel: particle-scale noise only);
        * force noise: rms of (F_y - its 5-frame centred moving average) over rms of the moving average,
          frames after 20 % of t_end (frames are instantaneous samples, so acoustic ringing shows up);
        * C spread: std / mean of the force coefficient F tan^2(beta) / (rho V^3 t) over 0.2-1 t_end.
        Writes docs/tables/entry_stability.{md,csv}, docs/figures/entry_stability_map.png.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import os
import sys
import time

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

import validate_lib as vl  # noqa: E402
from _entry_overhead import overhead  # noqa: E402

QUICK = False
REUSE = False

MODELS = {
    "uniform": dict(graded=1.0),
    "graded+var-h": dict(graded=3.0, h_mode="fixed", nnps="adt"),
    "graded+const-h": dict(graded=3.0, h_mode="constant", nnps="adt"),
}
COLORS = {"uniform": "C0", "graded+var-h": "C1", "graded+const-h": "C2"}
MARKERS = {"uniform": "o", "graded+var-h": "s", "graded+const-h": "^"}


def _runs_dir() -> str:
    return os.path.join(vl.RUNS, "entry_quick" if QUICK else "entry")


def _suffix() -> str:
    return "_quick" if QUICK else ""


def _tag(model: str, dx: float, extra: str = "") -> str:
    return f"{model.replace('+', '_')}_dx{dx:g}{extra}"


def _validation_wedge_path(scene_name: str, model: str, dx: float, options: dict):
    """The run of experiments/validate_wedge.py with the same settings, if that script makes one."""
    if QUICK or model == "graded+const-h":
        return None
    if scene_name == "wedge_drop" and set(options) <= {"dx"}:
        tag = f"dx_{dx:g}" if model == "uniform" else f"graded_3_dx_min_{dx:g}_adt"
    elif scene_name == "wedge_entry" and model == "uniform" and options.get("beta") == 30.0 and set(options) <= {"dx", "beta"}:
        tag = f"beta30_dx{dx:g}"
    elif scene_name == "capsule_3d" and model == "uniform" and options == {"setup": "seed"} and dx == 0.25:
        return os.path.join(vl.RUNS, "capsule_3d", "seed_dx0.25", "capsule_3d.h5")  # experiments/capsule_entry.py
    else:
        return None
    return os.path.join(vl.RUNS, "wedge", scene_name, tag, f"{scene_name}.h5")


def run_case(scene_name: str, model: str, dx: float, tag_extra: str = "", n_frames: int = 80, **options) -> dict:
    """One run (or its cached file with --reuse): summary numbers and the body's series."""
    import h5py

    import jsph
    opts = {**MODELS[model], "dx": dx, **options}
    scene = jsph.make_scene(scene_name, **opts)
    tag = _tag(model, dx, tag_extra)
    name = os.path.relpath(os.path.join(_runs_dir(), scene_name), vl.RUNS)
    path = os.path.join(vl.RUNS, name, tag, f"{scene_name}.h5")
    stopped, source = None, "run"
    other = _validation_wedge_path(scene_name, model, dx, options)
    if REUSE and os.path.exists(path) and _has(path, "entry_cpu"):
        with h5py.File(path, "r") as f:
            cpu = float(json.loads(f.attrs["entry_cpu"]))
            stopped = json.loads(f.attrs.get("entry_stopped", "null"))
            steps = int(f["diagnostics/step"][f["time"].shape[0] - 1])
        print(f"  [{name} {tag}] reusing {os.path.relpath(path, vl.ROOT)}", flush=True)
        source = "cached (this script)"
    elif REUSE and other is not None and os.path.exists(other) and _has(other, "validation_cpu"):
        path = other
        with h5py.File(path, "r") as f:
            cpu = float(json.loads(f.attrs["validation_cpu"]))
            steps = int(f["diagnostics/step"][f["time"].shape[0] - 1])
        script = "capsule_entry.py" if scene_name == "capsule_3d" else "validate_wedge.py"
        print(f"  [{name} {tag}] reusing {os.path.relpath(path, vl.ROOT)} ({script})", flush=True)
        source = f"{script} cache"
    else:
        t0 = time.process_time()
        try:
            s = vl.run(scene, name, tag, n_frames=n_frames)
            stopped, steps = s.stopped, s.n_steps
        except Exception as e:  # noqa: BLE001 -- a failed run is a result of the study
            stopped, steps = f"exception: {type(e).__name__}: {str(e)[:300]}", -1
            print(f"  [{name} {tag}] FAILED: {stopped}", flush=True)
        cpu = time.process_time() - t0
        if os.path.exists(path):
            with h5py.File(path, "a") as f:
                f.attrs["entry_cpu"] = json.dumps(cpu)
                f.attrs["entry_stopped"] = json.dumps(stopped)
                if steps < 0 and "diagnostics/step" in f:
                    steps = int(f["diagnostics/step"][f["time"].shape[0] - 1])
        print(f"      CPU {cpu:.1f} s", flush=True)
    series = _series(path) if os.path.exists(path) else None
    return {"scene": scene_name, "model": model, "dx": dx, "tag": tag, "n": scene.particles.n,
            "n_fluid": scene.scheme.n_fluid, "steps": steps, "cpu": cpu, "stopped": stopped, "path": path,
            "series": series, "source": source, "options": opts, "rho0": float(scene.params.rho0[0])}


def _series(path: str) -> dict:
    """jsph.scenes._wedge.wedge_series for 2D wedges; the same fields from the diagnostics for the 3D capsule
    (which has no cp_max, a KeyError in wedge_series)."""
    from jsph.io.hdf5 import read_diagnostics
    from jsph.scenes._wedge import wedge_series

    d = read_diagnostics(path)
    if "cp_max" in d:
        return wedge_series(path)
    return {"time": d["time"], "position": d["body_position"][:, 0], "velocity": d["body_velocity"][:, 0],
            "force": d["body_force"][:, 0], "torque": d["body_torque"][:, 0, 0],
            "angle": d["body_orientation"][:, 0, 0], "n_penetrated": d.get("n_penetrated")}


def _has(path: str, attr: str) -> bool:
    import h5py

    try:
        with h5py.File(path, "r") as f:
            return attr in f.attrs and "time" in f and f["time"].shape[0] > 1
    except OSError:
        return False


def _blew(r) -> str:
    return "no" if not r["stopped"] else "yes"


def _write(base: str, md: str, rows: list[dict], command: str):
    os.makedirs(vl.TABLES, exist_ok=True)
    path = os.path.join(vl.TABLES, base + _suffix())
    with open(path + ".md", "w") as f:
        f.write(f"<!-- written by `{command}`; do not edit by hand -->\n{md.rstrip()}\n\n"
                f"Command: `{command}` ({vl.environment()}).\n")
    if rows:
        keys = list(rows[0])
        with open(path + ".csv", "w", newline="") as f:
            w = csv.DictWriter(f, fieldnames=keys)
            w.writeheader()
            for r in rows:
                w.writerow({k: r.get(k, "") for k in keys})
    print(f"wrote {os.path.relpath(path, vl.ROOT)}.md/.csv")


def _fig_path(name: str) -> str:
    os.makedirs(vl.FIGURES, exist_ok=True)
    return os.path.join(vl.FIGURES, f"{name}{_suffix()}.png")


# ----------------------------------------------------------------------------------------------- asymmetric


def asymmetric(command: str):
    dx = 0.03 if QUICK else 0.01
    extra = dict(t_end=0.01) if QUICK else {}
    runs = [run_case("wedge_asymmetric", m, dx, **extra) for m in MODELS]
    uni = runs[0]
    head = ["model", "particles (fluid)", "steps", "CPU s", "CPU / uniform", "peak abs Fx [N/m]", "peak Fy [N/m]",
            "peak abs torque [N m/m]", "dFx vs uniform", "dFy vs uniform", "dT vs uniform", "peak Fy 5-frame avg",
            "roll end [deg]", "drift end [mm]", "speed end [m/s]", "v_y rel. L2 diff vs uniform", "n_penetrated max",
            "blow-up"]
    rows, csv_rows = [], []
    for r in runs:
        s = r["series"]
        r["fx"] = float(np.max(np.abs(s["force"][:, 0])))
        r["fy"] = float(np.max(s["force"][:, 1]))
        r["tq"] = float(np.max(np.abs(s["torque"])))
        r["roll"] = float(np.degrees(s["angle"][-1] - s["angle"][0]))
        r["drift"] = float(1e3 * (s["position"][-1, 0] - s["position"][0, 0]))
        r["pen"] = int(np.max(s["n_penetrated"])) if s["n_penetrated"] is not None else -1
        r["v_end"] = float(-s["velocity"][-1, 1])
        ma = np.convolve(s["force"][:, 1], np.ones(5) / 5, mode="same")
        r["fy_ma"] = float(np.max(ma[2:-2]))
    for r in runs:
        r["dv_l2"] = rel_l2(r, uni, "vertical velocity")
        d = [(r[k] - uni[k]) / uni[k] for k in ("fx", "fy", "tq")]
        rows.append([r["model"], f"{r['n']} ({r['n_fluid']})", r["steps"], f"{r['cpu']:.0f}",
                     f"{r['cpu'] / uni['cpu']:.2f}", r["fx"], r["fy"], r["tq"]]
                    + [f"{100 * v:+.1f} %" for v in d]
                    + [f"{r['fy_ma']:.4g} ({100 * (r['fy_ma'] - uni['fy_ma']) / uni['fy_ma']:+.1f} %)",
                       f"{r['roll']:.2f}", f"{r['drift']:.1f}", f"{r['v_end']:.3f}", f"{100 * r['dv_l2']:.2f} %", r["pen"], _blew(r) + (f" ({r['stopped']})" if r["stopped"] else "")])
        csv_rows.append({"model": r["model"], "dx_min": dx, "particles": r["n"], "fluid": r["n_fluid"],
                         "steps": r["steps"], "cpu_s": r["cpu"], "cpu_ratio": r["cpu"] / uni["cpu"], "fx_peak": r["fx"],
                         "fy_peak": r["fy"], "torque_peak": r["tq"], "dfx": d[0], "dfy": d[1], "dtorque": d[2],
                         "fy_peak_5frame_avg": r["fy_ma"], "roll_end_deg": r["roll"], "drift_end_mm": r["drift"],
                         "speed_end": r["v_end"], "vy_rel_l2_vs_uniform": r["dv_l2"], "n_penetrated_max": r["pen"],
                         "stopped": r["stopped"] or "", "source": r["source"]})
    md = (f"wedge_asymmetric (default options: 1.2 m, 25 deg, heel 10 deg, 94 kg/m, 5.05 m/s, free 3-DOF), "
          f"dx(_min) = {dx} m, 0-{1e3 * uni['series']['time'][-1]:.0f} ms, {len(uni['series']['time'])} frames; "
          "peaks over the frames (instantaneous samples: the loads ring after ~12 ms, so single-frame peaks are "
          "noisy; the 5-frame moving average is the steadier figure); differences relative to the uniform run; "
          "v_y rel. L2 diff: ||v_y - v_y,uniform|| / ||v_y,uniform|| over the frames.\n\n"
          + vl.md_table(head, rows))
    print(md)
    _write("entry_asymmetric", md, csv_rows, command)
    _asym_figures(runs)


def _asym_figures(runs):
    plt = vl.pyplot()
    fig, ax = plt.subplots(1, 3, figsize=(13, 3.6))
    for r in runs:
        s = r["series"]
        t = 1e3 * s["time"]
        kw = dict(color=COLORS[r["model"]], label=r["model"], lw=1.2)
        ax[0].plot(t, s["force"][:, 0], **kw)
        ax[1].plot(t, s["force"][:, 1], **kw)
        ax[2].plot(t, s["torque"], **kw)
    for a, lab in zip(ax, ("horizontal force Fx [N/m]", "vertical force Fy [N/m]", "moment about CoM [N m/m]")):
        a.set_xlabel("t [ms]")
        a.set_ylabel(lab)
        a.grid(alpha=0.3)
    ax[0].legend(fontsize=8)
    fig.suptitle(f"wedge_asymmetric, dx_min = {runs[0]['dx']} m: hydrodynamic loads", fontsize=10)
    fig.tight_layout()
    fig.savefig(_fig_path("entry_asymmetric_loads"), dpi=110)
    plt.close(fig)

    fig, ax = plt.subplots(1, 3, figsize=(13, 3.6))
    for r in runs:
        s = r["series"]
        t = 1e3 * s["time"]
        kw = dict(color=COLORS[r["model"]], label=r["model"], lw=1.2)
        ax[0].plot(t, np.degrees(s["angle"] - s["angle"][0]), **kw)
        ax[1].plot(t, 1e3 * (s["position"][:, 0] - s["position"][0, 0]), **kw)
        ax[2].plot(t, -s["velocity"][:, 1], **kw)
    for a, lab in zip(ax, ("roll angle [deg]", "horizontal drift [mm]", "downward speed [m/s]")):
        a.set_xlabel("t [ms]")
        a.set_ylabel(lab)
        a.grid(alpha=0.3)
    ax[0].legend(fontsize=8)
    fig.suptitle("wedge_asymmetric: body motion", fontsize=10)
    fig.tight_layout()
    fig.savefig(_fig_path("entry_asymmetric_motion"), dpi=110)
    plt.close(fig)

    from jsph.io.hdf5 import read_frame

    times = (0.0025, 0.005, 0.01) if QUICK else (0.01, 0.02, 0.04)
    fig, ax = plt.subplots(len(times), len(runs), figsize=(4.2 * len(runs), 2.6 * len(times)), squeeze=False)
    vmax = 0.0
    frames = {}
    for r in runs:
        t_all = r["series"]["time"]
        for k, tt in enumerate(times):
            i = int(np.argmin(np.abs(t_all - tt)))
            frames[r["model"], k] = read_frame(r["path"], i)
            fr = frames[r["model"], k]
            vmax = max(vmax, float(np.percentile(fr["pressure"][fr["kind"] == 0], 99.5)))
    for c, r in enumerate(runs):
        for k, tt in enumerate(times):
            fr = frames[r["model"], k]
            a = ax[k, c]
            x = fr["position"]
            fl, bd = fr["kind"] == 0, fr["kind"] == 2
            box = (x[:, 0] > 0.55) & (x[:, 0] < 1.95) & (x[:, 1] > 0.75) & (x[:, 1] < 1.55)
            sz = np.sqrt(fr["mass"] / fr["density"])
            sc = a.scatter(x[fl & box, 0], x[fl & box, 1], c=fr["pressure"][fl & box] / 1e3, s=(sz[fl & box] / 0.01) ** 2 * 5.0,
                           cmap="viridis", vmin=0, vmax=vmax / 1e3, lw=0)
            a.scatter(x[bd, 0], x[bd, 1], c="k", s=0.5, lw=0)
            a.set_xlim(0.55, 1.95)
            a.set_ylim(0.75, 1.55)
            a.set_aspect("equal")
            a.set_title(f"{r['model']}, t = {1e3 * fr['time']:.0f} ms", fontsize=8)
            a.tick_params(labelsize=6)
    fig.colorbar(sc, ax=ax, shrink=0.6, label="p [kPa]")
    fig.savefig(_fig_path("entry_asymmetric_surface"), dpi=110)
    plt.close(fig)
    print("wrote entry_asymmetric figures", flush=True)


# ------------------------------------------------------------------------------------------- speed_accuracy

#: scene -> (options, quantity, {model: dx levels})
LEVELS = {
    "wedge_drop": ({}, "vertical velocity",
                   {"uniform": (0.02, 0.01, 0.005), "graded+var-h": (0.01, 0.005), "graded+const-h": (0.01,)}),
    "wedge_entry": ({"beta": 30.0}, "vertical force",
                    {"uniform": (0.02, 0.01, 0.005), "graded+var-h": (0.01,), "graded+const-h": (0.01,)}),
    "wedge_asymmetric": ({}, "vertical velocity",
                         {"uniform": (0.02, 0.01, 0.005), "graded+var-h": (0.01,), "graded+const-h": (0.01,)}),
}
#: the 3D capsule (coarse: dx 0.25 m = D/20 is the finest affordable here), only with --capsule
#: dx = 1/3 m, not 0.35: 5 m / 0.35 m is no whole number of rows and the uniform lattice then stops a row short (water
#: 4.9 m deep, top row 0.1 m below the graded model's), which delays the impact by ~10 ms and spoils the comparison
CAPSULE = {"capsule_3d": ({"setup": "seed"}, "vertical velocity",
                          {"uniform": (0.5, 5 / 15, 0.25), "graded+var-h": (5 / 15,), "graded+const-h": (5 / 15,)})}
QUICK_LEVELS = {"wedge_entry": ({"beta": 30.0, "t_end": 0.01}, "vertical force",
                                {"uniform": (0.04, 0.03, 0.02), "graded+var-h": (0.03,)})}


def _quantity(series, what: str):
    up = series["velocity"].shape[1] - 1  # y in 2D, z in 3D
    return series["velocity"][:, up] if what == "vertical velocity" else series["force"][:, up]


def rel_l2(run, ref, what: str) -> float:
    t_r, q_r = ref["series"]["time"], _quantity(ref["series"], what)
    t, q = run["series"]["time"], _quantity(run["series"], what)
    sel = t_r <= t[-1] + 1e-12
    return float(np.linalg.norm(np.interp(t_r[sel], t, q) - q_r[sel]) / np.linalg.norm(q_r[sel]))


def matched_uniform_time(uni, e, key: str = "cpu"):
    """(t_uniform(E), 'interp' | 'extrap'): log-log along the uniform segment bracketing E (or the nearest);
    ``key``: "cpu" (whole run) or "cpu_step" (time stepping: the run's CPU minus its fixed overhead)."""
    pts = sorted([(u["err"], u[key]) for u in uni if u["err"] > 0 and math.isfinite(u["err"])], reverse=True)
    if len(pts) < 2 or not (e > 0):
        return float("nan"), "-"
    seg = None
    for k in range(len(pts) - 1):
        if pts[k + 1][0] <= e <= pts[k][0]:
            seg, how = k, "interp"
            break
    if seg is None:
        seg, how = (0 if e > pts[0][0] else len(pts) - 2), "extrap"
    (e0, t0), (e1, t1) = pts[seg], pts[seg + 1]
    if e1 >= e0:
        return float("nan"), "non-monotone"
    f = (math.log(e) - math.log(e0)) / (math.log(e1) - math.log(e0))
    return math.exp(math.log(t0) + f * (math.log(t1) - math.log(t0))), how


def speed_accuracy(command: str, capsule: bool = False):
    levels = QUICK_LEVELS if QUICK else {**LEVELS, **(CAPSULE if capsule else {})}
    all_rows, panels = [], []
    for scene_name, (options, what, per_model) in levels.items():
        runs = [run_case(scene_name, m, dx, **options) for m, dxs in per_model.items() for dx in dxs]
        uni = [r for r in runs if r["model"] == "uniform"]
        ref = min(uni, key=lambda r: r["dx"])
        for r in runs:
            r["err"] = rel_l2(r, ref, what) if r is not ref else 0.0
            if scene_name == "capsule_3d" or QUICK:
                r["overhead"] = float("nan")
            else:
                o = {k: v for k, v in r["options"].items() if v is not None}
                r["overhead"] = overhead(_runs_dir(), scene_name, o, 80)["overhead"]
            r["cpu_step"] = r["cpu"] - r["overhead"]
        for r in runs:
            if r["model"] == "uniform":
                r["t_match"], r["how"] = float("nan"), "-"
                r["t_match_step"], r["how_step"] = float("nan"), "-"
            else:
                r["t_match"], r["how"] = matched_uniform_time([u for u in uni if u is not ref], r["err"])
                r["t_match_step"], r["how_step"] = matched_uniform_time([u for u in uni if u is not ref], r["err"],
                                                                        "cpu_step")
            same = [u for u in uni if u["dx"] == r["dx"]]
            r["same_dx_ratio"] = r["cpu"] / same[0]["cpu"] if same else float("nan")
            all_rows.append(r)
        panels.append((scene_name, what, runs, ref))
    head = ["scene", "model", "dx_min", "particles (fluid)", "steps", "CPU s", "fixed overhead s", "source",
            "error vs finest uniform", "CPU / uniform same dx", "uniform CPU at equal error",
            "graded / uniform at equal error", "stepping: graded / uniform at equal error", "blow-up"]
    rows, csv_rows = [], []
    for r in all_rows:
        ratio = r["cpu"] / r["t_match"] if math.isfinite(r["t_match"]) else float("nan")
        ratio_step = r["cpu_step"] / r["t_match_step"] if math.isfinite(r["t_match_step"]) else float("nan")
        r["ratio"], r["ratio_step"] = ratio, ratio_step
        rows.append([r["scene"], r["model"], r["dx"], f"{r['n']} ({r['n_fluid']})", r["steps"], f"{r['cpu']:.0f}",
                     f"{r['overhead']:.0f}" if math.isfinite(r["overhead"]) else "n/a",
                     r["source"], "(reference)" if r["err"] == 0 else f"{100 * r['err']:.3f} %",
                     f"{r['same_dx_ratio']:.2f}" if r["model"] != "uniform" else "",
                     f"{r['t_match']:.0f} ({r['how']})" if math.isfinite(r["t_match"]) else "",
                     f"{100 * ratio:.0f} %" if math.isfinite(ratio) else "",
                     f"{100 * ratio_step:.0f} % ({r['how_step']})" if math.isfinite(ratio_step) else "", _blew(r)])
        csv_rows.append({"scene": r["scene"], "model": r["model"], "dx_min": r["dx"], "particles": r["n"],
                         "fluid": r["n_fluid"], "steps": r["steps"], "cpu_s": r["cpu"], "source": r["source"],
                         "quantity": [p[1] for p in panels if p[0] == r["scene"]][0], "rel_l2_error": r["err"],
                         "cpu_ratio_same_dx": r["same_dx_ratio"], "uniform_cpu_at_equal_error": r["t_match"],
                         "match": r["how"], "ratio_at_equal_error": ratio, "overhead_s": r["overhead"],
                         "stepping_ratio_at_equal_error": ratio_step, "stopped": r["stopped"] or ""})
    md = ("Error: relative L2 norm of the history (wedge_drop, wedge_asymmetric: the wedge's vertical velocity; "
          "wedge_entry: the vertical force) against the finest uniform run of the same scene, over all its frames "
          "(wedges 0-40 ms, 80 frames; capsule 0-120 ms), the run interpolated at the reference's frame times. Equal-error ratio: CPU time "
          "of the graded run over the uniform CPU time at the same error, log-log interpolation between the two "
          "coarser uniform runs (interp) or along their line beyond them (extrap). CPU: time.process_time of the run's "
          "process, one pinned core. Fixed overhead: compilation, start and validation, measured on a 2-frame run of "
          "the same scene and options in a fresh process (`experiments/_entry_overhead.py`); the stepping ratio "
          "compares CPU minus that overhead (n/a: not measured).\n\n" + vl.md_table(head, rows)
          + "".join(f"\n\n{p[0]}: the reference (uniform dx {p[3]['dx']:g}) stopped early -- {p[3]['stopped']} -- so "
                    f"its errors are over 0-{1e3 * p[3]['series']['time'][-1]:.1f} ms." for p in panels if p[3]["stopped"]))
    print(md)
    _write("entry_speed_accuracy", md, csv_rows, command)
    plt = vl.pyplot()
    fig, axes = plt.subplots(1, len(panels), figsize=(4.6 * len(panels), 3.8), squeeze=False)
    for a, (scene_name, what, runs, ref) in zip(axes[0], panels):
        for m in MODELS:
            pts = sorted([r for r in runs if r["model"] == m and r is not ref], key=lambda r: r["cpu"])
            if pts:
                a.loglog([r["cpu"] for r in pts], [100 * r["err"] for r in pts], marker=MARKERS[m], color=COLORS[m],
                         label=m, ls="-" if m == "uniform" else "none")
                for r in pts:
                    a.annotate(f"{r['dx']:.3g}", (r["cpu"], 100 * r["err"]), fontsize=7, xytext=(3, 3),
                               textcoords="offset points")
                st = [r for r in pts if math.isfinite(r["cpu_step"]) and r["cpu_step"] > 0]
                if st:
                    a.loglog([r["cpu_step"] for r in st], [100 * r["err"] for r in st], marker=MARKERS[m],
                             color=COLORS[m], mfc="none", label=f"{m}: stepping only",
                             ls=":" if m == "uniform" else "none")
        uni = sorted([r for r in runs if r["model"] == "uniform" and r is not ref], key=lambda r: -r["err"])
        errs = [r["err"] for r in runs if r is not ref and r["err"] > 0]
        if len(uni) >= 2 and errs:
            e_line = np.geomspace(min(errs) * 0.8, max(errs) * 1.2, 30)
            t_line = np.array([matched_uniform_time(uni, e)[0] for e in e_line])
            a.loglog(t_line, 100 * e_line, color=COLORS["uniform"], ls="--", lw=0.8, label="uniform (log-log line)")
            a.loglog(0.35 * t_line, 100 * e_line, color="k", ls=":", lw=0.8, label="35 % of uniform time (target)")
            t_step = np.array([matched_uniform_time(uni, e, "cpu_step")[0] for e in e_line])
            if np.all(np.isfinite(t_step)):
                a.loglog(0.35 * t_step, 100 * e_line, color="grey", ls=":", lw=0.8,
                         label="35 % of uniform stepping time")
        a.set_xlabel("CPU time [s] (one core; filled: whole run, hollow: stepping only)")
        a.set_ylabel(f"rel. L2 error of {what} [%]")
        window = f", 0-{1e3 * ref['series']['time'][-1]:.0f} ms" + (" (ref. blew up)" if ref["stopped"] else "")
        a.set_title(f"{scene_name} (ref.: uniform dx {ref['dx']:g}, {ref['cpu']:.0f} s{window})", fontsize=8)
        a.grid(alpha=0.3, which="both")
        a.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(_fig_path("entry_speed_accuracy"), dpi=110)
    plt.close(fig)


# ------------------------------------------------------------------------------------------------ stability

DEPTH = 0.1
#: water depth of the stability runs: 1.12 m = 28 x 0.04 (the scene's 1.1 m is no whole number of 0.04 m rows:
#: the uniform lattice then stops a row short, 0.02 m below the graded model's surface)
WATER_DEPTH = 1.12
#: sound speed of the stability runs [m/s], the same at every V (c0_factor = C0 / max(V, sqrt(g D))): with the
#: scene's default c0 = 12 max(V, sqrt(g D)) the runs at V >= 3.3 m/s are one non-dimensional problem (gravity
#: aside) and their noise is the same (--quick check: V 5 and 20 agree to 0.3 %); V = 20 m/s is Mach 0.2
C0 = 100.0
SPEEDS = (2.5, 5.0, 10.0, 20.0)
DXS = (0.04, 0.02, 0.01)


def _cubic_w(r, h):
    q = r / h
    s = 10.0 / (7.0 * math.pi * h * h)
    return s * np.where(q < 1, 1 - 1.5 * q**2 + 0.75 * q**3, np.where(q < 2, 0.25 * (2 - q) ** 3, 0.0))


def pressure_noise(frame, rho0: float, v: float) -> float:
    from scipy.spatial import cKDTree

    fl = frame["kind"] == 0
    x, p, h = frame["position"][fl].astype(float), frame["pressure"][fl].astype(float), frame["h"][fl].astype(float)
    vol = (frame["mass"][fl] / frame["density"][fl]).astype(float)
    if not (np.all(np.isfinite(x)) and np.all(np.isfinite(p))):
        return float("nan")
    tree = cKDTree(x)
    pairs = tree.query_pairs(2.0 * float(h.max()), output_type="ndarray")
    i, j = pairs[:, 0], pairs[:, 1]
    w = _cubic_w(np.linalg.norm(x[i] - x[j], axis=1), 0.5 * (h[i] + h[j]))
    w0 = _cubic_w(np.zeros_like(h), h)
    num = vol * p * w0 + np.bincount(i, vol[j] * p[j] * w, len(p)) + np.bincount(j, vol[i] * p[i] * w, len(p))
    den = vol * w0 + np.bincount(i, vol[j] * w, len(p)) + np.bincount(j, vol[i] * w, len(p))
    return float(np.sqrt(np.mean(((p - num / den) / (rho0 * v * v)) ** 2)))


def stability_metrics(r, speed: float) -> dict:
    from jsph.io.hdf5 import read_frame

    s = r["series"]
    out = {"frames": 0, "t_last": float("nan"), "pen_max": -1, "p_noise": float("nan"), "f_noise": float("nan"),
           "c_spread": float("nan")}
    if s is None:
        return out
    t, fy = s["time"], s["force"][:, 1]
    out.update(frames=len(t), t_last=float(t[-1]),
               pen_max=int(np.max(s["n_penetrated"])) if s["n_penetrated"] is not None else -1)
    nf = len(t)
    out["p_noise"] = float(np.nanmean([pressure_noise(read_frame(r["path"], k), r["rho0"], speed)
                                       for k in range(max(1, nf - 3), nf)])) if nf > 1 else float("nan")
    t_end = DEPTH / speed if not QUICK else 0.5 * DEPTH / speed
    sel = t >= 0.2 * t_end
    if sel.sum() >= 7 and np.all(np.isfinite(fy)):
        ma = np.convolve(fy, np.ones(5) / 5, mode="same")
        sel[:2] = False
        sel[-2:] = False
        out["f_noise"] = float(np.sqrt(np.mean((fy[sel] - ma[sel]) ** 2)) / np.sqrt(np.mean(ma[sel] ** 2)))
        c = fy[sel] * math.tan(math.radians(30.0)) ** 2 / (r["rho0"] * speed**3 * t[sel])
        out["c_spread"] = float(np.std(c) / abs(np.mean(c)))
    return out


def stability(command: str):
    speeds, dxs = ((5.0, 20.0), (0.04,)) if QUICK else (SPEEDS, DXS)
    depth = 0.5 * DEPTH if QUICK else DEPTH
    rows = []
    for dx in dxs:
        for speed in speeds:
            for m in MODELS:
                r = run_case("wedge_entry", m, dx, tag_extra=f"_V{speed:g}", n_frames=10 if QUICK else 30,
                             beta=30.0, speed=speed, t_end=depth / speed, depth=WATER_DEPTH,
                             c0_factor=C0 / max(speed, math.sqrt(9.81 * WATER_DEPTH)))
                met = stability_metrics(r, speed)
                t_blow = float("nan")
                if r["stopped"] and "t = " in str(r["stopped"]):
                    try:
                        t_blow = float(str(r["stopped"]).split("t = ")[1].split(")")[0].split(";")[0])
                    except ValueError:
                        pass
                row = {"model": m, "speed": speed, "dx_min": dx, "particles": r["n"], "steps": r["steps"],
                       "cpu_s": r["cpu"], "t_end": depth / speed, "blew_up": bool(r["stopped"]), "t_blow": t_blow,
                       "stopped": (r["stopped"] or "").split("; frames")[0], **met}
                print(f"    {m} V {speed} dx {dx}: blew {row['blew_up']} pen {met['pen_max']} p_noise "
                      f"{met['p_noise']:.3g} f_noise {met['f_noise']:.3g} C spread {met['c_spread']:.3g}", flush=True)
                rows.append(row)
    head = ["model", "V [m/s]", "dx_min", "particles", "steps", "CPU s", "blew up (t)", "n_pen max",
            "p noise / (rho V^2)", "F noise", "C spread", "stopped"]
    md_rows = [[r["model"], r["speed"], r["dx_min"], r["particles"], r["steps"], f"{r['cpu_s']:.0f}",
                (f"yes ({1e3 * r['t_blow']:.2f} ms)" if r["blew_up"] else "no"), r["pen_max"], r["p_noise"],
                r["f_noise"], r["c_spread"], r["stopped"]] for r in rows]
    md = (f"wedge_entry (beta 30 deg, water depth {WATER_DEPTH} m, prescribed constant speed V, c0 = {C0:g} m/s "
          f"at every V), run until the apex is {depth} m deep (t_end = {depth} m / V, {10 if QUICK else 30} frames). Noise measures: "
          "experiments/entry_study.py docstring.\n\n" + vl.md_table(head, md_rows))
    print(md)
    _write("entry_stability", md, rows, command)
    _stability_map(rows, speeds, dxs)


def _stability_map(rows, speeds, dxs):
    plt = vl.pyplot()
    from matplotlib.colors import LogNorm

    fig, axes = plt.subplots(2, len(MODELS), figsize=(4.6 * len(MODELS), 7.4), squeeze=False,
                             gridspec_kw=dict(hspace=0.45, wspace=0.35))
    vals = {"p_noise": [r["p_noise"] for r in rows if np.isfinite(r["p_noise"]) and r["p_noise"] > 0],
            "f_noise": [r["f_noise"] for r in rows if np.isfinite(r["f_noise"]) and r["f_noise"] > 0]}
    for row_k, (key, label) in enumerate((("p_noise", "pressure noise / (rho V^2)"), ("f_noise", "force noise"))):
        v = vals[key] or [1e-3, 1e-1]
        norm = LogNorm(vmin=min(v), vmax=max(v))
        for c, m in enumerate(MODELS):
            a = axes[row_k, c]
            grid = np.full((len(dxs), len(speeds)), np.nan)
            for r in rows:
                if r["model"] == m:
                    grid[dxs.index(r["dx_min"]), speeds.index(r["speed"])] = r[key] if r[key] and r[key] > 0 else np.nan
            im = a.imshow(grid, norm=norm, cmap="magma_r", origin="upper", aspect="auto")
            for r in rows:
                if r["model"] != m:
                    continue
                i, j = dxs.index(r["dx_min"]), speeds.index(r["speed"])
                txt = f"{r[key]:.2g}" if np.isfinite(r[key]) else "-"
                if r["blew_up"]:
                    txt = "BLOW-UP\n" + (f"{1e3 * r['t_blow']:.1f} ms" if np.isfinite(r["t_blow"]) else "")
                if r["pen_max"] > 0:
                    txt += f"\npen {r['pen_max']}"
                a.text(j, i, txt, ha="center", va="center", fontsize=7,
                       color="red" if r["blew_up"] else ("blue" if r["pen_max"] > 0 else "k"),
                       bbox=dict(facecolor="white", alpha=0.7, lw=0, pad=1))
            a.set_xticks(range(len(speeds)), [f"{s:g}" for s in speeds])
            a.set_yticks(range(len(dxs)), [f"{d:g}" for d in dxs])
            a.set_xlabel("impact speed V [m/s]")
            a.set_ylabel("dx_min [m]")
            a.set_title(f"{m}: {label}", fontsize=8)
        fig.colorbar(im, ax=list(axes[row_k]), shrink=0.8)
    fig.suptitle(f"wedge_entry stability map (beta 30, c0 = {C0:g} m/s, to {DEPTH} m depth); red: blow-up, "
                 "blue: fluid inside the wedge", fontsize=9)
    fig.savefig(_fig_path("entry_stability_map"), dpi=110)
    plt.close(fig)
    print("wrote entry_stability_map", flush=True)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("study", choices=("asymmetric", "speed_accuracy", "stability"))
    ap.add_argument("--quick", action="store_true", help="tiny settings (smoke test), outputs with a _quick suffix")
    ap.add_argument("--capsule", action="store_true", help="speed_accuracy: add capsule_3d (coarse, ~5 min)")
    ap.add_argument("--reuse", action="store_true", help="take runs whose files exist (results/validation/entry, "
                    "and validate_wedge.py's results/validation/wedge)")
    args = ap.parse_args(argv)
    global QUICK, REUSE
    QUICK, REUSE = args.quick, args.reuse
    command = "taskset -c 0 python experiments/entry_study.py " + " ".join(argv if argv is not None else sys.argv[1:])
    t0 = time.process_time()
    if args.study == "speed_accuracy":
        speed_accuracy(command, capsule=args.capsule)
    else:
        {"asymmetric": asymmetric, "stability": stability}[args.study](command)
    print(f"total CPU of this process: {time.process_time() - t0:.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
