"""Accuracy against cost, old and new schemes (issue 12, item 5): hydrostatic tank, dam break, Taylor-Green.

Four models per scene, each a curve over resolutions, all in one process and interleaved by
resolution (every model at its k-th resolution, then the (k+1)-th) so that machine load affects
them alike:

* ``old uniform`` / ``old graded``  the former scheme,
* ``new uniform`` / ``new graded``  the new one,

where "graded" is the particle diffusion model graded to R = 3 (growth 1.2) with variable h
(``h_mode = fixed``, h_i = 1.23 dx_i), as in ``experiments/cost_accuracy.py``; n is then the
resolution of the fine region (dx_min = L / n).

Hydrostatic tank (``--scene hydrostatic``, H = W = 1 m, t_end = 0.5 s, a frame every 0.02 s):
  old = ``gradient_correction=False, quiet_start=False`` (the former scene), new = the scene
  default (kernel-gradient corrected pressure term + quiet start ``jsph.run.settle``).
  Error (``experiments/validate_hydrostatic.py``'s measures): e = (p - rho0 g (H - y)) / (rho0 g H);
  ``error`` = the worst interior RMS of e over all frames from t = 0 (interior: 3 dx_min from the
  bottom and from the surface), ``error_max`` = the worst |e| of any fluid particle in any frame.
  Cost of the new scheme = time stepping + the quiet start (``settle_cpu``: the relaxation's CPU
  time, measured warm, i.e. its second call, compilation excluded like the stepping's).
Dam break (``--scene dam_break``): old = ``scheme=standard`` (delta-SPH 0.1 + Monaghan alpha 0.02,
  no shift: the scene default until session 17), new = the default since session 17 (``scheme=riemann``:
  the low-dissipation Riemann solver of Zhang, Hu & Adams 2017, no shift; before session 17 "new" was
  ``shifting=consistent``, which lost on P1: docs/validation.md). Two measures, two sets of runs:
  * front: the Martin & Moyce column (a = 2.25 in, tank 5a), n = a / dx_min, to T = t sqrt(2g/a) =
    2.6; error = mean |Z - Z_exp| / Z_exp at the experiment's times (``surge_front_error``); graded:
    ``fine_floor = 4`` as in cost_accuracy.py;
  * P1: Lobovsky et al. (2014), H = 300 mm (column 2H x H, tank 1.61 m, ``validate_lobovsky.py``'s
    set-up), n = H / dx_min, probe P1 on the downstream wall at z = 3 mm sampled every 2.5e-4 s,
    run to t sqrt(g/H) = 3.5 (the impact and 0.6-1.0 after it: cheaper than the 7 of
    validate_lobovsky.py, and the peak window is [1.5, 3.5] instead of [1.5, 7]); error =
    |peak / peak_exp - 1| of the P1 record smoothed by a centred moving average over 0.05 in
    t sqrt(g/H) (``error``; the raw peak's error is ``error_raw``). Graded: the whole floor fine
    (``fine_floor = 0``, the default), so that the downstream wall's foot, where P1 is, is fine.
Taylor-Green (``--scene taylor_green``, Re = 100, t = 0-1, 40 frames): old = the scheme of the issue's first
  measurements (``background_pressure=1 ale=false delta=0 pressure=symmetric viscous_correction=false``), new =
  the default (difference-form pressure, corrected viscosity, consistent shift, p_b = 0); n = 1 / dx_min;
  error = the mode amplitude's |A / A_exact - 1| at t = 1 (``scenes.taylor_green.decay_errors``; the decay-rate
  and u_max errors beside it). Graded: fine at the unit cell's faces, coarse in its middle (the scene's region
  of interest; the flow has no preferred region, so this tests the graded model, not a saving).
Cost: the process CPU time (``time.process_time``) of the time stepping, compilation excluded
(``experiments/_vh_loop.py``: a warm-up chunk first), pinned to one core: run it with
``taskset -c 1``. Every run is timed ``--repeat`` times (default 2; repeats in further interleaved
passes over all models) and the smallest CPU time is kept. The P1 runs are timed once by default
(``--repeat-p1``, default 1: they are the longest).
"Ratio at matched accuracy" (``cost_accuracy.matched_ratio``): a point's CPU time over the CPU time
that a reference curve (old uniform, and new uniform) needs for the same error, interpolated
log-log between the two reference points bracketing it on a decreasing stretch; NaN where the error
is outside that curve's range or the curve does not decrease there.

    taskset -c 1 python experiments/cost_accuracy_schemes.py --scene hydrostatic
    taskset -c 1 python experiments/cost_accuracy_schemes.py --scene dam_break
    taskset -c 1 python experiments/cost_accuracy_schemes.py --scene taylor_green
    taskset -c 1 python experiments/cost_accuracy_schemes.py --scene hydrostatic --quick   # smoke run
Outputs: docs/tables/cost_accuracy_schemes_<scene>.{md,csv}, docs/figures/cost_accuracy_schemes_<scene>.png
(``--quick``: ``..._quick``).
"""

from __future__ import annotations

import argparse
import csv
import math
import os
import sys
import time

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

from _vh_loop import run  # noqa: E402
from cost_accuracy import _fmt  # noqa: E402
from validate_lobovsky import _smooth as smooth  # noqa: E402  (centred moving average)

from jsph.scenes.taylor_green import FORMER_SCHEME as TGV_FORMER  # noqa: E402  (options only)

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
G, RHO0 = 9.81, 1000.0

#: the four models: (scheme, grid)
MODELS = ("old uniform", "old graded", "new uniform", "new graded")
GRADED = dict(graded=3.0, growth=1.2, h_mode="fixed")
SCHEME_OPTIONS = {
    "hydrostatic": {"old": dict(gradient_correction=False, quiet_start=False), "new": {}},
    "dam_break": {"old": dict(scheme="standard"), "new": {}},
    # old: the scheme of the first measurements (background pressure, plain shift, no delta-SPH);
    # new: the default since session 16 (difference-form pressure, corrected viscosity, consistent shift)
    "taylor_green": {"old": TGV_FORMER, "new": {}},
}
#: resolutions n per scene, measure and model kind ("uniform" / "graded")
LEVELS = {
    "hydrostatic": {"hydro": {"uniform": (10, 15, 20, 30, 40), "graded": (15, 20, 30, 40, 60)}},
    "dam_break": {"front": {"uniform": (15, 20, 30, 40), "graded": (15, 20, 30, 40)},
                  "p1": {"uniform": (20, 30), "graded": (20, 30, 40)}},
    "taylor_green": {"tgv": {"uniform": (25, 50, 100), "graded": (25, 50, 100)}},
}
QUICK = {
    "hydrostatic": {"hydro": {"uniform": (10, 15), "graded": (15,)}},
    "dam_break": {"front": {"uniform": (10,), "graded": (12,)}, "p1": {"uniform": (10,), "graded": ()}},
    "taylor_green": {"tgv": {"uniform": (20,), "graded": (20,)}},
}

# --- hydrostatic -------------------------------------------------------------------------------------------------
HYDRO_T_END, HYDRO_FRAMES = 0.5, 25


def _scheme(model):
    return model.split()[0]


def _grid(model):
    return model.split()[1]


def _grid_options(model, extra=None):
    return {**GRADED, **(extra or {})} if _grid(model) == "graded" else {}


def hydro_errors(y, p, dx, H=1.0):
    """(interior RMS, max over all) of e = (p - rho0 g (H - y)) / (rho0 g H); interior: 3 dx from the
    bottom and from the surface."""
    e = (np.asarray(p) - RHO0 * G * (H - np.asarray(y))) / (RHO0 * G * H)
    sel = (y > 3 * dx) & (y < H - 3 * dx)
    return float(np.sqrt(np.mean(e[sel] ** 2))), float(np.abs(e).max())


def hydro_case(model, n):
    import jsph

    dx = 1.0 / n
    opts = {**SCHEME_OPTIONS["hydrostatic"][_scheme(model)], **_grid_options(model)}
    settle_cpu = 0.0
    if _scheme(model) == "new":
        from jsph.run.settle import settle

        # the new scheme's scene is make_scene(...) = settle(make_scene(..., quiet_start=False)); the quiet start
        # is done here, timed: its first call compiles, the second (same scene) is the warm cost that is counted
        raw = jsph.make_scene("hydrostatic", dx=dx, **{**opts, "quiet_start": False})
        c0 = time.process_time()
        settle(raw)
        settle_first = time.process_time() - c0
        c0 = time.process_time()
        scene = settle(raw)
        settle_cpu = time.process_time() - c0
    else:
        scene = jsph.make_scene("hydrostatic", dx=dx, **opts)
        settle_first = 0.0
    nf = scene.scheme.n_fluid

    def diag(state):
        p = state.particles
        rms, mx = hydro_errors(np.asarray(p.position[:nf, 1]), np.asarray(p.pressure[:nf]), dx)
        return {"rms": rms, "max": mx}

    res = run(scene, HYDRO_T_END, HYDRO_FRAMES, callback=diag, warmup=True)
    ok = not res["stopped"]
    row = _row(scene, model, n, res, error=max(d["rms"] for d in res["diags"]) if ok else float("nan"),
               error_max=max(d["max"] for d in res["diags"]) if ok else float("nan"))
    row.update(settle_cpu=settle_cpu, settle_cpu_first=settle_first)
    row["_retime"] = lambda: run(scene, HYDRO_T_END, HYDRO_FRAMES, warmup=False)
    return row


# --- dam break: front --------------------------------------------------------------------------------------------
A_MM, T_MAX = 0.05715, 2.6


def front_case(model, n):
    import jsph
    from jsph.scenes.dam_break import surge_front_error

    opts = {**SCHEME_OPTIONS["dam_break"][_scheme(model)], **_grid_options(model, dict(fine_floor=4.0))}
    scene = jsph.make_scene("dam_break", dx=A_MM / n, **opts)
    nf, dx = scene.scheme.n_fluid, scene.options["dx"]
    t_scale = math.sqrt(2 * G / A_MM)

    def front(state):
        x = np.asarray(state.particles.position[:nf])
        floor = x[:, 1] < 3 * dx
        z = (float(x[floor, 0].max()) + 0.5 * dx) / A_MM if floor.any() else float("nan")
        return {"T": float(state.time) * t_scale, "Z": z}

    t_end = T_MAX / t_scale
    res = run(scene, t_end, 52, callback=front, warmup=True)
    T = np.asarray([d["T"] for d in res["diags"]])
    Z = np.asarray([d["Z"] for d in res["diags"]])
    fe = surge_front_error(T, Z, t_max=T_MAX) if not res["stopped"] else {}
    row = _row(scene, model, n, res, error=fe.get("front_mean_rel_error", float("nan")),
               error_signed=fe.get("front_mean_signed_rel_error", float("nan")))
    row["_retime"] = lambda: run(scene, t_end, 52, warmup=False)
    return row


# --- dam break: Lobovsky P1 --------------------------------------------------------------------------------------
H_L, TANK_L, PROBE_DT, P1_T_END, P1_WINDOW = 0.3, 1.61, 2.5e-4, 3.5, (1.5, 3.5)
P1_REF = "03_dam_break/lobovsky_2014_H300mm_sensor_P1.csv"


def peak(t, p, window=P1_WINDOW):
    """(peak, time of peak, lowest value later than 0.3 after the peak) of p(t) for t in ``window``."""
    t, p = np.asarray(t), np.asarray(p)
    sel = (t >= window[0]) & (t <= window[1])
    k = int(np.argmax(p[sel]))
    tp = float(t[sel][k])
    after = (t > tp + 0.3) & (t <= window[1])
    return float(p[sel][k]), tp, float(p[after].min()) if after.any() else float("nan")


def p1_reference():
    from jsph.reference import read

    ref = read(P1_REF)
    return peak(ref["t_sqrt_g_over_H"], ref["p_over_rho_g_H"])


def p1_case(model, n):
    import jsph
    from jsph.driver.probes import ProbeSampler

    dx = H_L / n
    a = 2 * H_L
    n_a = round(a / dx)
    L = round(TANK_L / a * n_a) * (a / n_a)  # the scene's own rounding of the tank length
    opts = {**SCHEME_OPTIONS["dam_break"][_scheme(model)], **_grid_options(model)}
    scene = jsph.make_scene("dam_break", a=a, height=0.5, tank_length=TANK_L / a, tank_height=2.0, dx=dx,
                            probes=f"{L},0.003", probe_dt=PROBE_DT, **opts)
    t_scale = math.sqrt(G / H_L)
    t_end = P1_T_END / t_scale
    n_chunks = int(math.ceil(t_end / PROBE_DT - 1e-9))
    sampler = ProbeSampler(scene)

    def probe(state):
        sampler.sample(state)
        return {}

    res = run(scene, t_end, n_chunks, callback=probe, warmup=True)
    t = np.asarray(sampler.times) * t_scale
    p = np.asarray(sampler.values)[:, 0] / (RHO0 * G * H_L)
    exp_peak = p1_reference()[0]
    if res["stopped"]:
        raw = sm = (float("nan"),) * 3
    else:
        raw, sm = peak(t, p), peak(t, smooth(t, p, 0.05))
    row = _row(scene, model, n, res, error=abs(sm[0] / exp_peak - 1), error_raw=abs(raw[0] / exp_peak - 1),
               peak_smoothed=sm[0], peak_raw=raw[0], t_peak=raw[1], min_after_raw=raw[2], min_after_smoothed=sm[2])
    row["_retime"] = lambda: run(scene, t_end, n_chunks, warmup=False)
    row["_curve"] = (t, p)
    return row


# --- Taylor-Green ------------------------------------------------------------------------------------------------
TGV_T_END, TGV_FRAMES = 1.0, 40


def tgv_case(model, n):
    """Mode-amplitude error at t = 1 against exp(-8 pi^2 t / Re) (``scenes.taylor_green.decay_errors``); graded:
    fine at the unit cell's faces, coarse in its middle (the scene's region of interest), dx_min = 1 / n."""
    import jsph
    from jsph.scenes.taylor_green import decay_errors, mode_amplitude

    opts = {**SCHEME_OPTIONS["taylor_green"][_scheme(model)], **_grid_options(model)}
    scene = jsph.make_scene("taylor_green", dx=1.0 / n, **opts)

    def amp(state):
        p = state.particles
        x, v, m = (np.asarray(a, np.float64) for a in (p.position, p.velocity, p.mass))
        return {"time": float(state.time), "amplitude": mode_amplitude(x, v, m),
                "umax": float(np.max(np.linalg.norm(v, axis=1)))}

    res = run(scene, TGV_T_END, TGV_FRAMES, callback=amp, warmup=True)
    if res["stopped"]:
        err = {}
    else:
        err = decay_errors({k: np.asarray([d[k] for d in res["diags"]]) for k in ("time", "amplitude", "umax")}, 100.0)
    row = _row(scene, model, n, res, error=err.get("amplitude_rel_error_final", float("nan")),
               decay_rate_error=err.get("decay_rate_rel_error", float("nan")),
               umax_error=err.get("umax_rel_error_final", float("nan")))
    row["_retime"] = lambda: run(scene, TGV_T_END, TGV_FRAMES, warmup=False)
    return row


CASES = {"hydro": hydro_case, "front": front_case, "p1": p1_case, "tgv": tgv_case}


def _row(scene, model, n, res, **kw):
    return {"measure": None, "model": model, "n": n, "dx_min": scene.options["dx"], "n_particles": scene.n_particles,
            "n_fluid": scene.scheme.n_fluid, "n_steps": res["n_steps"], "cpu_step": res["cpu_time"],
            "timings": 1, "stopped": res["stopped"] or "", **kw}


# --- analysis ----------------------------------------------------------------------------------------------------
def cost(r):
    """The charted cost: time stepping CPU + the quiet start's (0 where there is none)."""
    return r["cpu_step"] + r.get("settle_cpu", 0.0)


def add_ratios(rows):
    """cpu_ratio_vs_<ref> (ref = old uniform, new uniform): a point's cost over the reference curve's cost
    at the same error (cost_accuracy.matched_ratio), per measure."""
    from cost_accuracy import matched_ratio

    for measure in {r["measure"] for r in rows}:
        mrows = [r for r in rows if r["measure"] == measure]
        for r in mrows:
            r["cost"] = cost(r)
        for ref in ("old uniform", "new uniform"):
            col = "cpu_ratio_vs_" + ref.replace(" ", "_")
            curve = sorted([r for r in mrows if r["model"] == ref and not r["stopped"]], key=lambda r: r["n"])
            others = [r for r in mrows if r["model"] != ref]
            for r, q in zip(others, matched_ratio(curve, others, "error", "cost")):
                r[col] = q
            for r in mrows:
                r.setdefault(col, float("nan"))


COLS = ["measure", "model", "n", "dx_min", "n_particles", "n_fluid", "n_steps", "cpu_step", "settle_cpu",
        "settle_cpu_first", "cost", "timings", "error", "error_max", "error_signed", "error_raw", "decay_rate_error",
        "umax_error", "peak_smoothed",
        "peak_raw", "t_peak", "min_after_raw", "min_after_smoothed", "cpu_ratio_vs_old_uniform",
        "cpu_ratio_vs_new_uniform", "stopped"]
YLABEL = {"tgv": "mode-amplitude error at t = 1 (|A / A_exact - 1|)",
          "hydro": "worst interior RMS of (p - rho0 g (H-y)) / (rho0 g H) over the run",
          "front": "surge-front error vs Martin & Moyce (mean |Z - Z_exp| / Z_exp)",
          "p1": "P1 peak error |peak/peak_exp - 1| (smoothed 0.05 t sqrt(g/H))"}
TITLE = {"tgv": "Taylor-Green vortex, Re = 100, t = 0-1", "hydro": "hydrostatic tank, t = 0-0.5 s",
         "front": "dam break: surge front (Martin & Moyce 1952)",
         "p1": "dam break: P1 impact peak (Lobovsky et al. 2014, H = 300 mm)"}
STYLE = {"old uniform": ("k", "o", "--"), "old graded": ("tab:red", "s", "--"),
         "new uniform": ("tab:blue", "o", "-"), "new graded": ("tab:green", "s", "-")}


def write_outputs(rows, scene_name, out, quick, command, notes=""):
    import validate_lib as vl

    suffix = "_quick" if quick else ""
    base = os.path.join(out, "tables", f"cost_accuracy_schemes_{scene_name}{suffix}")
    os.makedirs(os.path.dirname(base), exist_ok=True)
    cols = [c for c in COLS if any(c in r for r in rows)]
    with open(base + ".csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=cols, extrasaction="ignore")
        w.writeheader()
        w.writerows(rows)
    with open(base + ".md", "w") as f:
        f.write(f"<!-- written by `{command}`; do not edit by hand -->\n")
        if notes:
            f.write(notes.rstrip() + "\n\n")
        f.write("| " + " | ".join(cols) + " |\n|" + "---|" * len(cols) + "\n")
        f.writelines("| " + " | ".join(_fmt(r.get(c, "")) for c in cols) + " |\n" for r in rows)
        f.write(f"\nCommand: `{command}` ({vl.environment()}).\n")

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    measures = [m for m in ("hydro", "front", "p1", "tgv") if any(r["measure"] == m for r in rows)]
    fig, axes = plt.subplots(1, len(measures), figsize=(5.6 * len(measures), 4.3), squeeze=False)
    for ax, m in zip(axes[0], measures):
        for model in MODELS:
            pts = sorted([r for r in rows if r["measure"] == m and r["model"] == model and not r["stopped"]
                          and not math.isnan(r["error"])], key=lambda r: r["n"])
            if not pts:
                continue
            c, mk, ls = STYLE[model]
            ax.plot([cost(r) for r in pts], [r["error"] for r in pts], marker=mk, color=c, ls=ls, label=model)
            for r in pts:
                ax.annotate(str(r["n"]), (cost(r), r["error"]), fontsize=6, xytext=(3, 3), textcoords="offset points")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("CPU time [s], one pinned core, compile excluded" + (" (+ quiet start)" if m == "hydro" else ""))
        ax.set_ylabel(YLABEL[m], fontsize=8)
        ax.grid(alpha=0.3, which="both")
        ax.set_title(TITLE[m], fontsize=9)
        ax.legend(fontsize=7)
    fig.suptitle(f"{scene_name}: error against CPU time,\nold / new scheme x uniform / graded + variable h "
                 "(labels: n = L / dx_min)", fontsize=9)
    fig.tight_layout()
    path = os.path.join(out, "figures", f"cost_accuracy_schemes_{scene_name}{suffix}.png")
    os.makedirs(os.path.dirname(path), exist_ok=True)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return base + ".md", path


def read_table(path):
    """The rows of a written csv (numbers as float / int, text as str)."""
    from cost_accuracy import read_table as read

    return read(path, text=("measure", "model", "stopped"), ints=("n", "n_particles", "n_fluid", "n_steps", "timings"))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--scene", default="dam_break", choices=("dam_break", "hydrostatic", "taylor_green"))
    ap.add_argument("--quick", action="store_true", help="one or two coarse resolutions per model (smoke run)")
    ap.add_argument("--repeat", type=int, default=2, help="timing passes per run (smallest CPU time kept)")
    ap.add_argument("--repeat-p1", type=int, default=1, help="timing passes of the P1 runs")
    ap.add_argument("--out", default=os.path.join(ROOT, "docs"))
    ap.add_argument("--replot", action="store_true", help="redraw the figure and table from the saved csv")
    args = ap.parse_args(argv)
    command = "taskset -c 1 python experiments/cost_accuracy_schemes.py " + " ".join(
        a for a in (argv if argv is not None else sys.argv[1:]) if a != "--replot")
    if args.replot:
        rows = read_table(os.path.join(args.out, "tables", f"cost_accuracy_schemes_{args.scene}"
                                       f"{'_quick' if args.quick else ''}.csv"))
        notes = open(os.path.join(args.out, "tables", f"cost_accuracy_schemes_{args.scene}"
                                  f"{'_quick' if args.quick else ''}.md")).read().split("\n\n")[0].split("\n", 1)[1]
        write_outputs(rows, args.scene, args.out, args.quick, command.strip(),
                      notes if not notes.startswith("|") else "")
        return
    levels = (QUICK if args.quick else LEVELS)[args.scene]
    order = []  # interleaved: per measure, all models at their k-th resolution, then the (k+1)-th
    for measure, lv in levels.items():
        for k in range(max(len(v) for v in lv.values())):
            for model in MODELS:
                ns = lv[_grid(model)]
                if k < len(ns):
                    order.append((measure, model, ns[k]))
    rows, t_all = [], time.perf_counter()
    for measure, model, n in order:
        t0 = time.perf_counter()
        try:
            r = CASES[measure](model, n)
        except Exception as e:  # a refused option combination is a result, reported as such
            print(f"{measure} {model} n={n}: REFUSED/FAILED {type(e).__name__}: {e}", flush=True)
            r = {"model": model, "n": n, "cpu_step": float("nan"), "timings": 0, "error": float("nan"),
                 "stopped": f"{type(e).__name__}: {str(e).splitlines()[0][:200]}"}
        r["measure"] = measure
        r["wall_total"] = time.perf_counter() - t0
        rows.append(r)
        print(f"{measure:5s} {model:11s} n={n:3d} N={r.get('n_particles', 0):6d} steps {r.get('n_steps', 0):6d} "
              f"cpu {r['cpu_step']:.1f} s settle {r.get('settle_cpu', 0.0):.1f} s (first "
              f"{r.get('settle_cpu_first', 0.0):.1f}) wall {r['wall_total']:.0f} s error {r['error']:.4g} "
              f"{r['stopped']}", flush=True)
    for k in range(1, max(args.repeat, args.repeat_p1)):
        for r in rows:
            if r["stopped"] or "_retime" not in r or k >= (args.repeat_p1 if r["measure"] == "p1" else args.repeat):
                continue
            res = r["_retime"]()
            r["cpu_step"] = min(r["cpu_step"], res["cpu_time"])
            r["timings"] += 1
            print(f"  timing pass {k + 1}: {r['measure']} {r['model']:11s} n={r['n']:3d} cpu {res['cpu_time']:.1f} s "
                  f"-> kept {r['cpu_step']:.1f} s", flush=True)
    curves = {(r["model"], r["n"]): r.pop("_curve") for r in rows if "_curve" in r}
    for r in rows:
        r.pop("_retime", None)
    rows.sort(key=lambda r: (list(CASES).index(r["measure"]), MODELS.index(r["model"]), r["n"]))
    add_ratios(rows)
    notes = ""
    if args.scene == "taylor_green":
        notes = ("error: mode-amplitude error at t = 1; decay_rate_error: of the rate fitted to log A over the run; "
                 "umax_error: max |u| at t = 1 (all against exp(-8 pi^2 t / Re), Re = 100). old = background "
                 "pressure rho U^2, plain shift, no delta-SPH, symmetric pressure; new = the scene default.")
    if args.scene == "dam_break":
        pk, tp, mn = p1_reference()
        notes = (f"P1 experiment (digitised, window {P1_WINDOW}): peak {pk:.3f} rho g H at t sqrt(g/H) = {tp:.2f}, "
                 f"min after {mn:.2f}.")
        if curves:
            res_dir = os.path.join(ROOT, "results", "cost_accuracy_schemes")  # not part of the docs
            os.makedirs(res_dir, exist_ok=True)
            np.savez_compressed(os.path.join(res_dir, f"p1_curves{'_quick' if args.quick else ''}.npz"),
                                **{f"{m.replace(' ', '_')}_n{n}": np.vstack(c) for (m, n), c in curves.items()})
    table, fig = write_outputs(rows, args.scene, args.out, args.quick, command.strip(), notes)
    print(open(table).read())
    print(f"figure {fig}; table {table}; total {time.perf_counter() - t_all:.0f} s")


if __name__ == "__main__":
    main()
