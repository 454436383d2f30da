"""Rising bubbles (Hysing et al. 2009) against the reference: runs, table and figure.

    taskset -c 1 python experiments/validate_bubble.py run --scene hysing_tc1 --res 10 [--graded 2 --h-mode fixed]
        [--growth 1.15]   (graded models: the layers' spacing growth; tag ..._g2x1.15_fixed)
        [--set KEY=VALUE ... --suffix _name]   (any scene option; the tag gets the suffix)
    python experiments/validate_bubble.py report

``run`` simulates one case (r0/dx = res) into results/validation/bubble/<tag>/ and records its CPU time
(``time.process_time``: pin the process to one core); ``report`` reads every run there and writes
docs/tables/validation_bubble.md and docs/figures/validation_bubble_tc1.png: y_c(t), v(t), c(t) against the
MooNMD level-4 series, the benchmark quantities (c_min, v_max, y_c(3)) with their errors against the
finest-grid values of Hysing et al. (2009) Table XII (via ``hysing2009_table_values_finest_grid_secondary.csv``),
the observed convergence order, and the bubble's shape at t = 3 with the reference contour; for hysing_tc2
runs a second table against Hysing et al.'s Table XVI (``TC2_TABLE``) and docs/figures/bubble_2d_shapes.png
(bubble_2d is TC2's set-up: the finest TC2 run at the seed's times t sqrt(g/R) = 3.2, 4.8).
"""

from __future__ import annotations

import argparse
import glob
import json
import os
import sys
import time

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from validate_lib import FIGURES, ROOT, RUNS, fitted_order, md_table, write_table  # noqa: E402

REF = os.path.join(ROOT, "..", "shared", "reference", "01_rising_bubble_hysing")
TC1_TABLE = {"c_min": 0.9013, "t_c_min": 1.9041, "v_max": 0.2417, "t_v_max": 0.9213, "y_c3": 1.0813}  # TP2D
#: Hysing et al. (2009) Table XVI, test case 2, finest grids of TP2D / FreeLIFE / MooNMD, via the same secondary
#: source as the shipped TC1 csv (phydra-labs/phydrax, its Hysing qualification script's REFERENCES): first and
#: second maxima of the rise velocity (their split at t = 1.3), the first one's time, and y_c(3). Hysing et al.
#: report the groups apart after the break-up, so the late values differ by ~1-2 %; no circularity is given here.
TC2_TABLE = {"v_max1": (0.2524, 0.2514, 0.2502), "t_v_max1": (0.7332, 0.7281, 0.7317),
             "v_max2": (0.2434, 0.2440, 0.2393), "y_c3": (1.1380, 1.1249, 1.1376)}
TC2_SPLIT = 1.3
#: Adelsberger et al. (2014, WCCM XI) 3D test case 1 (the bubble_3d set-up): the benchmark's largest rise velocity
#: and its time, as quoted by one secondary source (the docstring of the twoasis 3D rising-bubble problem, G. Linga
#: 2026, "largest rise velocity 0.355 near t = 0.9"; found with the search corpus' find_string). The paper's series
#: (DROPS / NaSt3D / OpenFOAM) were not found; this one number is what the 3D rows are compared with.
BUBBLE_3D_QUOTE = {"v_max": 0.355, "t_v_max": 0.9}
#: the TC1 runs drawn in the figure: the scene's defaults ("") and the formulation before session 24 (tag suffix
#: _laplacian_top: viscous_stress=laplacian, datum=top, shifting=0)
FIGURE_VARIANTS = ("", "_laplacian_top")


def tag_of(a) -> str:
    t = f"{a.scene}_r{a.res:g}"
    if a.graded > 1:
        t += f"_g{a.graded:g}" + (f"x{a.growth:g}" if getattr(a, "growth", 0) else "") + f"_{a.h_mode}"
    if a.sides != "walls":
        t += f"_{a.sides}"
    return t + getattr(a, "suffix", "")


def parse_tag(tag: str):
    """(scene, r0/dx, variant) of a run's tag: "hysing_tc1_r20_g2_fixed" -> ("hysing_tc1", 20.0, "_g2_fixed")."""
    scene, rest = tag.split("_r", 1)
    res, _, variant = rest.partition("_")
    return scene, float(res), ("_" + variant if variant else "")


def scene_sets(a) -> dict:
    """``--set KEY=VALUE`` pairs as scene options (numbers as floats)."""
    out = {}
    for kv in getattr(a, "set", None) or []:
        if "=" not in kv:
            raise SystemExit(f"--set: expected KEY=VALUE, got {kv!r}")
        k, v = kv.split("=", 1)
        try:
            out[k] = float(v)
        except ValueError:
            out[k] = v
    return out


def do_run(a):
    import h5py

    import jsph
    from validate_lib import run

    opts = {"dx": jsph.scene_options(a.scene)["radius"].default / a.res}  # r0 / dx of the scene's own bubble
    if a.graded > 1:
        opts.update(graded=a.graded, h_mode=a.h_mode, nnps="adt")
        if a.growth:
            opts["growth"] = a.growth
    if a.t_end:
        opts["t_end"] = a.t_end
    if a.sides != "walls":
        opts["sides"] = a.sides
    opts.update(scene_sets(a))
    scene = jsph.make_scene(a.scene, **opts)
    t0 = time.process_time()
    s = run(scene, "bubble", tag_of(a), n_frames=a.frames)
    cpu = time.process_time() - t0
    with h5py.File(s.h5_path, "a") as f:
        f.attrs["validation_cpu"] = json.dumps({"cpu_time": cpu, "n_particles": int(scene.particles.n),
                                                "n_fluid": int(scene.scheme.n_fluid), "steps": int(s.n_steps),
                                                "stopped": str(s.stopped), "compile_time": s.compile_time})
    print(f"  cpu {cpu:.0f} s")


def _reference():
    sys.path.insert(0, os.path.join(ROOT, "..", "shared", "reference"))
    import refdata

    series = refdata.read(os.path.join(REF, "featflow_MooNMD_L4_tc1_timeseries.csv"))
    shape = refdata.read(os.path.join(REF, "featflow_MooNMD_L4_tc1_shape_t3.csv"))
    return {k: np.asarray(v, float) for k, v in series.items()}, {k: np.asarray(v, float) for k, v in shape.items()}


def quantities(path):
    """(diagnostics, recorded CPU info) of one run (``run`` stores the info as the attribute validation_cpu)."""
    import h5py

    from jsph.io.hdf5 import read_diagnostics

    d = read_diagnostics(path)
    with h5py.File(path, "r") as f:
        info = json.loads(f.attrs.get("validation_cpu", "{}"))
    return d, info


def period_average(t, v, period: float):
    """v averaged over the window [t - period/2, t + period/2] at every sample (a boxcar; shorter at the ends)."""
    return np.array([np.mean(v[np.abs(t - ti) <= 0.5 * period]) for ti in t])


def acoustic_period(path) -> float:
    """2 H / c0 of a run: the period of the closed box's slowest acoustic mode (H its height, c0 the liquid's)."""
    import importlib

    import h5py

    with h5py.File(path, "r") as f:
        params = json.loads(f.attrs["params"])
        scene = str(f.attrs["scene"])
    height = importlib.import_module(f"jsph.scenes.{scene}").CASE.size[-1]
    return 2.0 * float(height) / float(params["c0"][0])


def benchmark_values(d, period: float = 0.0):
    """c_min, v_max (raw, and of v averaged over ``period``: the acoustic ringing of the weakly compressible
    box filtered out; the reference series' own average is ``ref_v_max_avg``), y_c(3)."""
    t, v, y = d["time"], d["bubble_rise_velocity"], d["bubble_centroid"][:, -1]
    c = d.get("bubble_circularity", np.full(len(t), np.nan))  # 2D only
    iv, ic = int(np.nanargmax(v)), (int(np.nanargmin(c)) if np.isfinite(c).any() else 0)
    v_avg = period_average(t, v, period) if period > 0 else v
    return {"c_min": c[ic], "t_c_min": t[ic], "v_max": v[iv], "t_v_max": t[iv], "y_c3": float(np.interp(3.0, t, y)),
            "t_end": t[-1], "v_max_avg": float(np.nanmax(v_avg))}


def shapes_figure(paths, times=(1.0, 2.0, 3.0), name="validation_bubble_shapes.png"):
    """Both phases of each run at ``times`` (nearest frames): liquid light blue, light phase red; into
    docs/figures/``name``."""
    import h5py
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(len(paths), len(times), figsize=(3.2 * len(times), 5.6 * len(paths)), squeeze=False)
    for r, path in enumerate(paths):
        with h5py.File(path, "r") as f:
            t = f["time"][:]
            for c, tt in enumerate(times):
                k = int(np.argmin(np.abs(t - tt)))
                x, mat, kind = f["particles/position"][k], f["particles/material"][k], f["particles/kind"][k]
                fl = kind == 0
                ax[r, c].scatter(x[fl & (mat == 0), 0], x[fl & (mat == 0), 1], s=0.3, c="#9ecae1", lw=0)
                ax[r, c].scatter(x[fl & (mat == 1), 0], x[fl & (mat == 1), 1], s=0.6, c="#d62728", lw=0)
                ax[r, c].scatter(x[~fl, 0], x[~fl, 1], s=0.3, c="0.5", lw=0)
                ax[r, c].set_aspect("equal")
                ax[r, c].set_title(f"{os.path.basename(os.path.dirname(path))}  t = {t[k]:.2f}", fontsize=8)
    fig.tight_layout()
    fig.savefig(os.path.join(FIGURES, name), dpi=110)


def final_contour(path):
    """The 0.5 lines of the Shepard colour field of the last frame (the circularity's contour)."""
    import contourpy
    import h5py

    from jsph.scenes._bubble_diagnostics import colour_field

    with h5py.File(path, "r") as f:
        n = f["time"].shape[0]
        x, m, rho, h, mat, kind = (f["particles"][k][n - 1] for k in ("position", "mass", "density", "h",
                                                                       "material", "kind"))
    fl = kind == 0
    x, vol, h, c = x[fl].astype(float), (m / rho)[fl].astype(float), h[fl].astype(float), (mat[fl] >= 1) * 1.0
    lo, hi = x[c > 0].min(axis=0) - 3 * h.max(), x[c > 0].max(axis=0) + 3 * h.max()
    step = 0.5 * float(h.min()) / 1.23
    gx, gy = np.meshgrid(np.arange(lo[0], hi[0], step), np.arange(lo[1], hi[1], step))
    field = colour_field(x, vol, c, h, gx, gy)
    return contourpy.contour_generator(gx, gy, field).lines(0.5)


def tc2_figure(paths, name="validation_bubble_tc2.png"):
    """y_c(t), v(t) and c(t) of the test-case-2 runs at the scene's defaults and with the formulation before
    session 25 (``FIGURE_VARIANTS``), with TP2D's Table XVI values marked (no series is shipped for TC2): the first
    maximum at its time, the second maximum (t > ``TC2_SPLIT``) as a level, y_c(3)."""
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(1, 3, figsize=(13, 4))
    for path in paths:
        tag = os.path.basename(os.path.dirname(path))
        if parse_tag(tag)[2] not in FIGURE_VARIANTS:
            continue
        d, _ = quantities(path)
        lab = tag.replace("hysing_tc2_", "")
        ax[0].plot(d["time"], d["bubble_centroid"][:, -1], label=lab)
        ax[1].plot(d["time"], d["bubble_rise_velocity"], lw=1)
        ax[2].plot(d["time"], d["bubble_circularity"])
    ax[0].plot([3.0], [TC2_TABLE["y_c3"][0]], "k*", ms=10, label="TP2D (Hysing et al. 2009, Table XVI)")
    ax[1].plot([TC2_TABLE["t_v_max1"][0]], [TC2_TABLE["v_max1"][0]], "k*", ms=10)
    ax[1].hlines(TC2_TABLE["v_max2"][0], TC2_SPLIT, 3.0, colors="k", linestyles="--", lw=1)
    for k, (title, yl) in enumerate([("centroid y_c", "y_c"), ("rise velocity (dashed: TP2D's second maximum)",
                                                                "v"), ("circularity", "c")]):
        ax[k].set_title(title, fontsize=9)
        ax[k].set_xlabel("t")
        ax[k].set_ylabel(yl)
    ax[0].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(os.path.join(FIGURES, name), dpi=110)
    plt.close(fig)


def tc2_values(d, period: float) -> dict:
    """Test case 2's benchmark quantities of one run (raw and acoustic-period averaged maxima of v on both sides
    of ``TC2_SPLIT``, y_c(3) where the run got there, c_min)."""
    t, v, y = d["time"], d["bubble_rise_velocity"], d["bubble_centroid"][:, -1]
    v_avg = period_average(t, v, period)
    early, late = t <= TC2_SPLIT, t > TC2_SPLIT
    i1 = int(np.argmax(np.where(early, v, -np.inf)))
    out = {"v_max1": float(v[i1]), "t_v_max1": float(t[i1]), "v_max1_avg": float(np.max(v_avg[early])),
           "t_end": float(t[-1]), "c_min": float(np.nanmin(d["bubble_circularity"]))}
    if late.any():
        out.update(v_max2=float(np.max(v[late])), v_max2_avg=float(np.max(v_avg[late])))
    if t[-1] >= 2.999:
        out["y_c3"] = float(np.interp(3.0, t, y))
    return out


def tc2_row(tag, d, info, period) -> list:
    """One hysing_tc2 run's row of the test-case-2 table (``tc2_text``): its values and errors against TP2D."""
    q = tc2_values(d, period)

    def err(k):
        ref = TC2_TABLE[k.removesuffix("_avg")][0]
        return (q[k] - ref) / ref * 100 if k in q else "-"

    return [tag, info.get("n_fluid", "-"), info.get("steps", "-"), info.get("cpu_time", float("nan")), q["t_end"],
            q["v_max1"], q["t_v_max1"], q["v_max1_avg"], q.get("v_max2", "-"), q.get("v_max2_avg", "-"),
            q.get("y_c3", "-"), err("v_max1"), err("v_max1_avg"), err("v_max2_avg"), err("y_c3"), q["c_min"]]


def tc2_text(rows) -> str:
    """The table of the hysing_tc2 runs (``tc2_row``) against Hysing et al.'s Table XVI (``TC2_TABLE``)."""
    if not rows:
        return ""
    ref = "; ".join(f"{k} {' / '.join(f'{x:g}' for x in vals)}" for k, vals in TC2_TABLE.items())
    return ("\n\nTest case 2 (1000:1) against Hysing et al. (2009) Table XVI, finest grids of TP2D / FreeLIFE / MooNMD "
            f"({ref}; via the secondary source named in this script), errors against TP2D. v_max1 / v_max2: the "
            f"largest v for t <= {TC2_SPLIT:g} / after; avg: v averaged over the acoustic period 2H/c0 as above; "
            "t reached < 3: the run stopped (the column says where).\n\n"
            + md_table(["run", "fluid", "steps", "CPU s", "t reached", "v_max1", "t(v_max1)", "v_max1 avg", "v_max2",
                        "v_max2 avg", "y_c(3)", "v_max1 err %", "v_max1 avg err %", "v_max2 avg err %",
                        "y_c(3) err %", "c_min"], rows))


def bubble_3d_row(tag, d, info, period) -> list:
    """One bubble_3d run against ``BUBBLE_3D_QUOTE``: v near the quoted maximum's time (averaged over the acoustic
    period, as every v_max avg here), the largest averaged v and its time, y_c(3)."""
    t, v, y = d["time"], d["bubble_rise_velocity"], d["bubble_centroid"][:, -1]
    v_avg = period_average(t, v, period)
    i = int(np.argmax(v_avg))
    ref = BUBBLE_3D_QUOTE["v_max"]
    v_at = float(np.interp(BUBBLE_3D_QUOTE["t_v_max"], t, v_avg))
    return [tag, info.get("n_fluid", "-"), info.get("steps", "-"), info.get("cpu_time", float("nan")), float(t[-1]),
            v_at, (v_at - ref) / ref * 100, float(v_avg[i]), float(t[i]), (float(v_avg[i]) - ref) / ref * 100,
            float(np.interp(3.0, t, y)) if t[-1] >= 2.999 else "-"]


def bubble_3d_text(rows) -> str:
    if not rows:
        return ""
    return ("\n\n3D test case 1 (`bubble_3d`) against the largest rise velocity of Adelsberger et al. (2014), "
            f"{BUBBLE_3D_QUOTE['v_max']:g} near t = {BUBBLE_3D_QUOTE['t_v_max']:g}, as one secondary source quotes it "
            "(named in this script; the benchmark's series were not found). v: averaged over the acoustic period "
            "2H/c0.\n\n"
            + md_table(["run", "fluid", "steps", "CPU s", "t reached", f"v({BUBBLE_3D_QUOTE['t_v_max']:g})",
                        "err % vs v_max", "v_max avg", "t(v_max avg)", "v_max avg err %", "y_c(3)"], rows))


def report(a):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    series, shape = _reference()
    runs = sorted(glob.glob(os.path.join(RUNS, "bubble", "*", "*.h5")))
    rows, conv, tc2_rows, rows_3d = [], {}, [], []
    fig, ax = plt.subplots(1, 4, figsize=(17, 4))
    ax[0].plot(series["t"], series["y_centroid"], "k-", lw=2, label="MooNMD L4")
    ax[1].plot(series["t"], series["v_rise"], "k-", lw=2)
    ax[2].plot(series["t"], series["circularity"], "k-", lw=2)
    ax[3].plot(shape["x"], shape["y"], "k.", ms=1.5, label="MooNMD L4, t = 3")
    for path in runs:
        tag = os.path.basename(os.path.dirname(path))
        d, info = quantities(path)
        period = acoustic_period(path)
        q = benchmark_values(d, period)
        scene, res, variant = parse_tag(tag)
        if scene == "hysing_tc2":
            tc2_rows.append(tc2_row(tag, d, info, period))
        if scene == "bubble_3d":
            rows_3d.append(bubble_3d_row(tag, d, info, period))
        err = {k: (q[k] - TC1_TABLE[k]) / TC1_TABLE[k] * 100 for k in ("c_min", "v_max", "y_c3")} \
            if scene == "hysing_tc1" and q["t_end"] >= 2.999 else {}
        if err:  # against the reference series averaged over the same window
            ref_avg = float(np.max(period_average(series["t"], series["v_rise"], period)))
            err["v_max_avg"] = (q["v_max_avg"] - ref_avg) / ref_avg * 100
        rows.append([tag, info.get("n_fluid", "-"), info.get("steps", "-"), info.get("cpu_time", float("nan")),
                     q["c_min"], q["t_c_min"], q["v_max"], q["t_v_max"], q["v_max_avg"],
                     q["y_c3"] if q["t_end"] >= 2.999 else "-",
                     err.get("c_min", "-"), err.get("v_max", "-"), err.get("v_max_avg", "-"), err.get("y_c3", "-"),
                     float(d["bubble_volume"][-1] / d["bubble_volume"][0] - 1) * 100,
                     float(np.max(np.abs(d["material_mass"] - d["material_mass"][0])))])
        if err and not variant.startswith("_g"):  # one convergence series per formulation variant
            conv.setdefault(scene + variant, []).append((0.25 / res, err))
        if scene == "hysing_tc1" and variant in FIGURE_VARIANTS:  # the defaults and the previous formulation
            lab = tag.replace("hysing_tc1_", "")
            ax[0].plot(d["time"], d["bubble_centroid"][:, -1], label=lab)
            ax[1].plot(d["time"], d["bubble_rise_velocity"])
            ax[2].plot(d["time"], d["bubble_circularity"])
            if q["t_end"] >= 2.999:
                for line in final_contour(path):
                    ax[3].plot(line[:, 0], line[:, 1], "-", lw=1.2, label=lab)
                    lab = None
    for k, (name, yl) in enumerate([("centroid y_c", "y_c"), ("rise velocity", "v"), ("circularity", "c"),
                                    ("interface at t = 3 (0.5 colour contour)", "y")]):
        ax[k].set_title(name)
        ax[k].set_xlabel("t" if k < 3 else "x")
        ax[k].set_ylabel(yl)
    ax[3].set_aspect("equal")
    ax[0].legend(fontsize=7)
    ax[3].legend(fontsize=7)
    fig.tight_layout()
    os.makedirs(FIGURES, exist_ok=True)
    fig.savefig(os.path.join(FIGURES, "validation_bubble_tc1.png"), dpi=110)
    header = ["run", "fluid", "steps", "CPU s", "c_min", "t(c_min)", "v_max", "t(v_max)", "v_max (2H/c0 avg)",
              "y_c(3)", "c_min err %", "v_max err %", "v_max avg err %", "y_c(3) err %", "bubble volume drift %",
              "max mass change"]
    text = ("Hysing et al. (2009) test case 1 (errors against the finest-grid TP2D values c_min 0.9013, v_max "
            "0.2417, y_c(3) 1.0813; targets at the finest run: y_c(3) 1 %, v_max 3 %, c_min 3 %). "
            "v_max (2H/c0 avg): the maximum of v(t) averaged over one period of the closed box's slowest "
            "acoustic mode (2 H / c0 = 0.29 s for TC1: a boxcar centred on each frame), which filters out the "
            "weakly compressible liquid's ringing that the incompressible reference does not have; its error "
            "is against the MooNMD series averaged the same way (0.2406).\n\n"
            + md_table(header, rows))
    for scene, pts in conv.items():
        if len(pts) >= 2:
            h = [p[0] for p in pts]
            text += f"\n\nObserved order ({scene}, uniform, |error| vs dx): " + ", ".join(
                f"{k} {fitted_order(h, [abs(p[1][k]) for p in pts]):.2f}" for k in ("c_min", "v_max", "v_max_avg",
                                                                                   "y_c3"))
    text += tc2_text(tc2_rows) + bubble_3d_text(rows_3d)
    tc2_figure([p for p in runs if parse_tag(os.path.basename(os.path.dirname(p)))[0] == "hysing_tc2"])
    write_table("bubble", text, "python experiments/validate_bubble.py report")
    finest = {}
    for p in [q for q in runs if "hysing" in q]:  # the finest uniform 2D run of each scene at its defaults
        sc, res, variant = parse_tag(os.path.basename(os.path.dirname(p)))
        if not variant and res > finest.get(sc, (0, None))[0]:
            finest[sc] = (res, p)
    if finest:
        shapes_figure([finest[k][1] for k in sorted(finest)])
    if "hysing_tc2" in finest:  # bubble_2d is TC2's set-up: its shapes at the seed's times t sqrt(g/R) = 3.2, 4.8
        from jsph.scenes.bubble_2d import SHAPE_TIMES

        shapes_figure([finest["hysing_tc2"][1]], times=SHAPE_TIMES, name="bubble_2d_shapes.png")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    r = sub.add_parser("run")
    r.add_argument("--scene", default="hysing_tc1")
    r.add_argument("--res", type=float, default=10.0, help="r0 / dx (r0: the scene's bubble radius)")
    r.add_argument("--graded", type=float, default=1.0)
    r.add_argument("--h-mode", default="fixed")
    r.add_argument("--t-end", type=float, default=0.0)
    r.add_argument("--frames", type=int, default=150)
    r.add_argument("--growth", type=float, default=0.0, help="graded models: spacing growth per layer (0: the "
                   "scene's 1.1; a larger one reaches the stretching ratio in a smaller box)")
    r.add_argument("--sides", default="walls", help="the bubble scenes' side walls: walls (free slip) | symmetric | "
                   "no_slip")
    r.add_argument("--set", action="append", metavar="KEY=VALUE",
                   help="a scene option (repeatable), e.g. --set viscous_stress=full; name the run with --suffix")
    r.add_argument("--suffix", default="", help="appended to the run's tag (e.g. _fs)")
    sub.add_parser("report")
    a = ap.parse_args(argv)
    do_run(a) if a.cmd == "run" else report(a)


if __name__ == "__main__":
    main()
