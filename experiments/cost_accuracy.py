"""Cost at equal accuracy: uniform vs graded + variable-h models (issue 4, evidence 2).

Models (each a curve over resolutions; all timed side by side in one process, interleaved by
resolution so that machine load affects them alike):

* ``uniform``        graded = 1 (the reference model), dx = a / n, uniform walls;
* ``graded+var-h``   particle diffusion model graded to R = 3 (growth 1.2) with the dam break's
                     region of interest (its docstring): fine (dx_min = a / n) at the column's
                     front and bottom faces, and graded walls that are fine along the floor up
                     to x = 4a (``fine_floor = 4``: no fluid gets past 3.4a by T = 2.6) and
                     coarsen away from it; h_mode = fixed (h_i = 1.23 dx_i, the seed's
                     variable h), h_ij = (h_i + h_j)/2. The tank (5a x 3a) is the same for
                     every model;
* ``graded+const-h`` the same particles with one h (the seed's constant-h algorithm), a few
                     resolutions only (it is the counter-example, not a candidate).

Accuracy:
* dam break: mean |Z - Z_exp| / Z_exp of the surge front against Martin & Moyce (1952) at their
  times T = t sqrt(2 g / a) <= 2.6 (four points: 0.83, 1.22, 2.00, 2.55), and, as a second
  measure, the rms difference of Z(T) from the finest uniform run over T in [0.4, 2.6];
* hydrostatic tank (``--scene hydrostatic``): rms of (p - rho0 g (H - y)) / (rho0 g H) over
  the interior fluid at t_end.
Cost: time stepping wall time (``step_time``: compilation excluded by a warm-up chunk; each
run's total wall time incl. compilation is in the table as ``wall_total``) and the process CPU
time of the same steps (``cpu_time``). The runs are timed ``--repeat`` times (default 2), the
repeats in a second interleaved pass over all models, and the smallest time of each is kept: the
machine is shared with other jobs, whose load shows as spikes in single runs. Run it pinned to
one core (``taskset -c 1``) so that both models get the same single thread; CPU time then equals
wall time on an idle core and does not count other jobs' time slices on a busy one.
"Ratio at matched accuracy": for a graded point with error E, the uniform model's time at the
same E is interpolated on the uniform curve (log-log, between the two uniform points that
bracket E); ratio = t_graded / t_uniform(E). Reported only where E lies inside the uniform
curve's range and that curve is monotone there. The reference of ``error_vs_finest`` is the
finest uniform run (n = 80), which is not itself a point of the curves (nor timed twice).

    taskset -c 1 python experiments/cost_accuracy.py     # dam break, ~45 min on one busy core
    python experiments/cost_accuracy.py --scene hydrostatic
    python experiments/cost_accuracy.py --quick          # two resolutions per model (smoke run)
Outputs: docs/figures/vh_cost_accuracy_<scene>.png, docs/tables/vh_cost_accuracy_<scene>.{md,csv}.
"""

from __future__ import annotations

import _timing_env  # noqa: F401,I001  (first: no persistent compilation cache in timed runs)

import argparse
import csv
import math
import os
import sys
import time

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

from _vh_loop import run

import jsph

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
G, A = 9.81, 0.05715
T_MAX = 2.6

MODELS = {
    "uniform": dict(graded=1.0),
    "graded+var-h": dict(graded=3.0, growth=1.2, h_mode="fixed"),
    "graded+const-h": dict(graded=3.0, growth=1.2, h_mode="constant"),
}
#: per-scene options of the graded models (the region of interest the accuracy measure needs)
GRADED_OPTIONS = {"dam_break": dict(fine_floor=4.0), "hydrostatic": {}}
#: resolutions n (dx = L / n) per scene and model
LEVELS = {
    "dam_break": {"uniform": (15, 20, 30, 40, 50, 60, 80), "graded+var-h": (15, 20, 30, 40, 50, 60),
                  "graded+const-h": (20, 40)},
    "hydrostatic": {"uniform": (10, 15, 20, 30), "graded+var-h": (15, 20, 30, 40), "graded+const-h": (20, 30)},
}
QUICK = {"dam_break": {"uniform": (10, 20), "graded+var-h": (15, 20), "graded+const-h": ()},
         "hydrostatic": {"uniform": (10, 15), "graded+var-h": (15, 20), "graded+const-h": ()}}


#: neighbour search per model (set from --nnps-uniform / --nnps-graded)
NNPS = {"uniform": "improved_linked_list", "graded": "improved_linked_list"}


def _nnps(model: str) -> str:
    return NNPS["uniform" if model == "uniform" else "graded"]


def _options(scene_name: str, model: str) -> dict:
    return {**MODELS[model], **(GRADED_OPTIONS[scene_name] if model != "uniform" else {})}


def dam_break_case(model: str, n: int) -> dict:
    # the standard scheme of this chart's table (the dam break's default until session 17, before the Riemann one)
    scene = jsph.make_scene("dam_break", dx=A / n, nnps=_nnps(model), scheme="standard", **_options("dam_break", model))
    nf = scene.scheme.n_fluid
    dx = scene.options["dx"]
    t_scale = math.sqrt(2 * G / A)
    t_end = T_MAX / t_scale

    def front(state):
        x = np.asarray(state.particles.position[:nf])
        floor = x[:, 1] < 3 * dx
        z = (float(x[floor, 0].max()) + 0.5 * dx) / A if floor.any() else float("nan")
        return {"T": float(state.time) * t_scale, "Z": z}

    res = run(scene, t_end, 52, callback=front, warmup=True)
    from jsph.scenes.dam_break import surge_front_error

    T = np.asarray([d["T"] for d in res["diags"]])
    Z = np.asarray([d["Z"] for d in res["diags"]])
    err = surge_front_error(T, Z, t_max=T_MAX)["front_mean_rel_error"] if not res["stopped"] else float("nan")
    row = _row(scene, model=model, n=n, T=T, Z=Z, error=err, res=res)
    row["_retime"] = lambda: run(scene, t_end, 52, callback=front, warmup=False)
    return row


def hydrostatic_case(model: str, n: int, t_end: float = 0.3) -> dict:
    scene = jsph.make_scene("hydrostatic", dx=1.0 / n, nnps=_nnps(model), **_options("hydrostatic", model))
    nf = scene.scheme.n_fluid
    res = run(scene, t_end, 10, warmup=True)
    p = res["state"].particles
    y, pr = np.asarray(p.position[:nf, 1]), np.asarray(p.pressure[:nf])
    e = (pr - 1000.0 * G * (1.0 - y)) / (1000.0 * G)
    sel = (y > 0.1) & (y < 0.9)  # the same interior band for every resolution
    err = float(np.sqrt(np.mean(e[sel] ** 2))) if not res["stopped"] else float("nan")
    row = _row(scene, model=model, n=n, error=err, res=res)
    row["_retime"] = lambda: run(scene, t_end, 10, warmup=False)
    return row


def _row(scene, **kw):
    """One row of the table."""
    res = kw["res"]
    row = {"model": kw["model"], "n": kw["n"], "dx_min": scene.options["dx"], "n_particles": scene.n_particles,
           "n_fluid": scene.scheme.n_fluid, "n_steps": res["n_steps"], "step_time": res["step_time"],
           "cpu_time": res["cpu_time"], "timings": 1, "wall_total": None, "error": kw["error"], "stopped": res["stopped"] or "",
           "ms_per_step": 1e3 * res["step_time"] / max(res["n_steps"], 1),
           "K": res["state"].nbrs.max_neighbors, "nnps": scene.options["nnps"]}
    if "T" in kw:
        row["T"], row["Z"] = kw["T"], kw["Z"]
    return row


def matched_ratio(uni, pts, key="error", time_key="step_time"):
    """For each graded point (t, E = r[key]): t / t_uniform(E), with t_uniform(E) interpolated
    log-log between the two uniform points that bracket E on a decreasing stretch of the uniform
    curve (NaN where E is outside the uniform curve's range or the curve does not decrease there)."""
    uni = [r for r in uni if not math.isnan(r.get(key, float("nan")))]
    t_u = np.array([r[time_key] for r in uni])
    e_u = np.array([r[key] for r in uni])
    out = []
    for r in pts:
        e = r.get(key, float("nan"))
        ratio = float("nan")
        for k in range(len(uni) - 1):
            e0, e1 = e_u[k], e_u[k + 1]
            if not math.isnan(e) and e1 < e0 and e1 <= e <= e0:
                f = (math.log(e) - math.log(e0)) / (math.log(e1) - math.log(e0))
                t_match = math.exp(math.log(t_u[k]) + f * (math.log(t_u[k + 1]) - math.log(t_u[k])))
                ratio = r[time_key] / t_match
                break
        out.append(ratio)
    return out


#: (error column, time column) -> ratio column
RATIO_COLUMNS = {("error", "step_time"): "ratio_at_matched_error",
                 ("error_vs_finest", "step_time"): "ratio_at_matched_error_vs_finest",
                 ("error_vs_finest", "cpu_time"): "cpu_ratio_at_matched_error_vs_finest"}


def uniform_fit(rows, key="error_vs_finest", time_key="cpu_time"):
    """Least-squares power law t = c E^b through the uniform points (E = r[key], t = r[time_key]);
    returns (c, b, E_min, E_max) or None with fewer than three points. The uniform curve is not
    monotone everywhere (the front moves little between n = 30 and 40), so the fit is the smooth
    reading of it; the piecewise interpolation (matched_ratio) is the local one."""
    pts = [(r[key], r[time_key]) for r in rows if r["model"] == "uniform" and not r["stopped"]
           and not math.isnan(r.get(key, float("nan"))) and time_key in r]
    if len(pts) < 3:
        return None
    e, t = np.log(np.array(pts)).T
    b, log_c = np.polyfit(e, t, 1)
    return math.exp(log_c), float(b), float(np.exp(e.min())), float(np.exp(e.max()))


def add_matched_ratios(rows):
    """Ratios at matched accuracy (RATIO_COLUMNS; ``cpu_ratio_fit``: against the power-law fit of
    the uniform curve, within its error range) and, for reference, at the same dx_min
    (``cpu_ratio_same_dx``: graded CPU time over the uniform one at the same n)."""
    uni = sorted([r for r in rows if r["model"] == "uniform" and not r["stopped"]], key=lambda r: r["n"])
    for (key, tkey), col in RATIO_COLUMNS.items():
        if not all(tkey in r for r in rows):
            continue
        for model in MODELS:
            if model == "uniform":
                continue
            pts = [r for r in rows if r["model"] == model]
            for r, q in zip(pts, matched_ratio(uni, pts, key, tkey)):
                r[col] = q
        for r in rows:
            r.setdefault(col, float("nan"))
    fit = uniform_fit(rows)
    for r in rows:
        e = r.get("error_vs_finest", float("nan"))
        ok = fit is not None and r["model"] != "uniform" and not math.isnan(e) and fit[2] <= e <= fit[3]
        r["cpu_ratio_fit"] = r["cpu_time"] / (fit[0] * e ** fit[1]) if ok else float("nan")
    by_n = {r["n"]: r for r in uni}
    for r in rows:
        u = by_n.get(r["n"])
        ok = r["model"] != "uniform" and u is not None and "cpu_time" in r
        r["cpu_ratio_same_dx"] = r["cpu_time"] / u["cpu_time"] if ok else float("nan")


def read_table(path, text=("model", "nnps", "stopped"), ints=("n", "n_particles", "n_fluid", "n_steps", "K", "timings")):
    """The rows of a written csv: ``text`` columns as str, ``ints`` as int, the rest float (unparsable: NaN)."""
    rows = []
    with open(path) as f:
        for r in csv.DictReader(f):
            out = {}
            for k, v in r.items():
                if k in text:
                    out[k] = v
                else:
                    try:
                        out[k] = int(v) if k in ints else float(v)
                    except ValueError:
                        out[k] = float("nan")
            rows.append(out)
    return rows


def add_reference_error(rows):
    """rms of Z(T) - Z_ref(T) over T in [0.4, T_MAX], Z_ref the finest uniform run."""
    uni = [r for r in rows if r["model"] == "uniform" and not r["stopped"]]
    ref = max(uni, key=lambda r: r["n"])
    Tg = np.linspace(0.4, T_MAX, 40)
    zr = np.interp(Tg, ref["T"], ref["Z"])
    for r in rows:
        if r["stopped"] or r is ref or r["n"] > ref["n"]:  # finer than the reference: no error against it
            r["error_vs_finest"] = float("nan")
        else:
            r["error_vs_finest"] = float(np.sqrt(np.mean((np.interp(Tg, r["T"], r["Z"]) - zr) ** 2)))
    return ref["n"]


def write_outputs(rows, scene_name, out, quick, tag=""):
    suffix = ("_quick" if quick else "") + tag
    base_t = os.path.join(out, "tables", f"vh_cost_accuracy_{scene_name}{suffix}")
    os.makedirs(os.path.dirname(base_t), exist_ok=True)
    cols = ["model", "nnps", "n", "dx_min", "n_particles", "n_fluid", "K", "n_steps", "ms_per_step", "step_time",
            "cpu_time", "timings", "wall_total", "error", "error_vs_finest", "ratio_at_matched_error",
            "ratio_at_matched_error_vs_finest", "cpu_ratio_at_matched_error_vs_finest", "cpu_ratio_fit", "cpu_ratio_same_dx", "stopped"]
    cols = [c for c in cols if any(c in r for r in rows)]
    with open(base_t + ".csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=cols, extrasaction="ignore")
        w.writeheader()
        w.writerows(rows)
    with open(base_t + ".md", "w") as f:
        f.write("| " + " | ".join(cols) + " |\n|" + "---|" * len(cols) + "\n")
        f.writelines("| " + " | ".join(_fmt(r.get(c, "")) for c in cols) + " |\n" for r in rows)
    if any("T" in r for r in rows):  # the front curves Z(T) of every run, for re-analysis
        import json

        with open(base_t + "_fronts.json", "w") as f:
            json.dump([{"model": r["model"], "n": r["n"], "T": np.round(np.asarray(r["T"]), 5).tolist(),
                        "Z_over_a": np.round(np.asarray(r["Z"]), 5).tolist()} for r in rows if "T" in r], f)

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ylab = ("surge-front error vs Martin & Moyce (mean rel.)" if scene_name == "dam_break"
            else "pressure rms error / (rho0 g H)")
    npan = 3 if scene_name == "dam_break" else 2
    fig, axes = plt.subplots(1, npan, figsize=(4.6 * npan, 4.0))
    style = {"uniform": ("k", "o"), "graded+var-h": ("tab:blue", "s"), "graded+const-h": ("tab:red", "^")}
    tk = "cpu_time" if all("cpu_time" in r and not math.isnan(r["cpu_time"]) for r in rows) else "step_time"
    tlab = ("time-stepping CPU time [s] (one core, compile excluded)" if tk == "cpu_time"
            else "time-stepping wall time [s] (2-core CPU, compile excluded)")
    for model in MODELS:
        pts = [r for r in rows if r["model"] == model and not r["stopped"]]
        if not pts:
            continue
        c, m = style[model]
        for ax, xk in zip(axes[:2], (tk, "n_particles")):
            ax.plot([r[xk] for r in pts], [r["error"] for r in pts], marker=m, color=c, label=model)
            for r in pts:
                ax.annotate(f"{r['n']}", (r[xk], r["error"]), fontsize=6, xytext=(3, 3), textcoords="offset points")
        if npan == 3:
            n_ref = max(r["n"] for r in rows if r["model"] == "uniform")
            # points finer than the reference run have no error against it: left out
            q = [r for r in pts if not math.isnan(r.get("error_vs_finest", float("nan"))) and r["n"] <= n_ref]
            axes[2].plot([r[tk] for r in q], [r["error_vs_finest"] for r in q], marker=m, color=c,
                         label=model)
            for r in q:
                axes[2].annotate(f"{r['n']}", (r[tk], r["error_vs_finest"]), fontsize=6, xytext=(3, 3),
                                 textcoords="offset points")
    axes[0].set_xlabel(tlab)
    axes[1].set_xlabel("particles (fluid + wall)")
    for ax in axes[:2]:
        ax.set_ylabel(ylab)
    fit = uniform_fit(rows, time_key=tk) if npan == 3 else None
    if fit is not None:
        e = np.geomspace(fit[2], fit[3], 20)
        axes[2].plot(fit[0] * e ** fit[1], e, "--", color="grey", lw=1,
                     label=f"uniform fit t ~ E^{fit[1]:.2f}")
    if npan == 3:
        axes[2].set_xlabel(tlab)
        n_ref = max(r["n"] for r in rows if r["model"] == "uniform")
        axes[2].set_ylabel(f"rms Z/a difference from uniform n = {n_ref}")
        axes[2].set_yscale("log")
    from matplotlib.ticker import NullFormatter

    for ax in axes:
        ax.set_xscale("log")
        ax.xaxis.set_minor_formatter(NullFormatter())
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=7)
    fig.suptitle(f"{scene_name}: speed vs accuracy (labels: n = L/dx_min)", fontsize=10)
    fig.tight_layout()
    path = os.path.join(out, "figures", f"vh_cost_accuracy_{scene_name}{suffix}.png")
    os.makedirs(os.path.dirname(path), exist_ok=True)
    fig.savefig(path, dpi=130)
    plt.close(fig)
    return base_t + ".md", path


def _fmt(v):
    if v is None:
        return "—"
    if isinstance(v, float):
        return "—" if math.isnan(v) else f"{v:.4g}"
    return str(v)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--scene", default="dam_break", choices=("dam_break", "hydrostatic"))
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--nnps-uniform", default="improved_linked_list", help="neighbour search of the uniform model")
    ap.add_argument("--nnps-graded", default="adt", help="neighbour search of the graded models")
    ap.add_argument("--tag", default="", help="suffix of the output files")
    ap.add_argument("--repeat", type=int, default=2, help="timing passes per run (the smallest time is kept)")
    ap.add_argument("--out", default=os.path.join(ROOT, "docs"))
    ap.add_argument("--replot", action="store_true", help="recompute ratios and redraw from the saved table")
    args = ap.parse_args(argv)
    if args.replot:
        suffix = ("_quick" if args.quick else "") + args.tag
        rows = read_table(os.path.join(args.out, "tables", f"vh_cost_accuracy_{args.scene}{suffix}.csv"))
        n_ref = max(r["n"] for r in rows if r["model"] == "uniform")
        for r in rows:
            if r["n"] > n_ref:
                r["error_vs_finest"] = float("nan")
            r.pop("ratio_at_matched_error", None)
            r.pop("ratio_at_matched_error_vs_finest", None)
        add_matched_ratios(rows)
        table, fig = write_outputs(rows, args.scene, args.out, args.quick, args.tag)
        print(open(table).read())
        return
    NNPS.update(uniform=args.nnps_uniform, graded=args.nnps_graded)
    levels = (QUICK if args.quick else LEVELS)[args.scene]
    case = dam_break_case if args.scene == "dam_break" else hydrostatic_case
    # interleave: all models at their k-th resolution, then the (k+1)-th
    order = []
    for k in range(max(len(v) for v in levels.values())):
        for model, ns in levels.items():
            if k < len(ns):
                order.append((model, ns[k]))
    rows = []
    t_all = time.perf_counter()
    for model, n in order:
        t0 = time.perf_counter()
        r = case(model, n)
        r["wall_total"] = time.perf_counter() - t0
        rows.append(r)
        print(f"{model:15s} {r['nnps']:20s} K={r['K']:3d} n={n:3d} N={r['n_particles']:5d} (fluid {r['n_fluid']:5d}) "
              f"steps {r['n_steps']:5d} {r['ms_per_step']:.2f} ms/step step_time {r['step_time']:.1f} s cpu "
              f"{r['cpu_time']:.1f} s (total {r['wall_total']:.0f} s) error {r['error']:.4f} {r['stopped']}", flush=True)
    n_ref = max(r["n"] for r in rows if r["model"] == "uniform")
    for k in range(1, args.repeat):  # further interleaved timing passes; the smallest time is kept
        for r in rows:
            if r["stopped"] or (args.scene == "dam_break" and r["model"] == "uniform" and r["n"] == n_ref):
                continue  # the reference run is not a point of the curves
            res = r["_retime"]()
            r["step_time"], r["cpu_time"] = min(r["step_time"], res["step_time"]), min(r["cpu_time"], res["cpu_time"])
            r["ms_per_step"] = 1e3 * r["step_time"] / max(r["n_steps"], 1)
            r["timings"] += 1
            print(f"  timing pass {k + 1}: {r['model']:15s} n={r['n']:3d} step_time {res['step_time']:.1f} s cpu "
                  f"{res['cpu_time']:.1f} s -> kept {r['step_time']:.1f} / {r['cpu_time']:.1f} s", flush=True)
    for r in rows:
        r.pop("_retime", None)
    rows.sort(key=lambda r: (list(MODELS).index(r["model"]), r["n"]))
    if args.scene == "dam_break":
        n_ref = add_reference_error(rows)
        print(f"error_vs_finest: reference = uniform n = {n_ref}")
    add_matched_ratios(rows)
    table, fig = write_outputs(rows, args.scene, args.out, args.quick, args.tag)
    print(open(table).read())
    print(f"figure {fig}; table {table}; total {time.perf_counter() - t_all:.0f} s")


if __name__ == "__main__":
    main()
