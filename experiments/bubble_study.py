"""Multiphase studies: speed against accuracy (uniform vs graded), the stability map, performance.

Run pinned to one core (``taskset -c 1``): CPU times are ``time.process_time`` of the process around each run.

    taskset -c 1 python experiments/bubble_study.py speed_accuracy
        Reads the Hysing TC1 runs of ``experiments/validate_bubble.py`` (results/validation/bubble/): uniform at
        r0/dx = 10, 20, 30 and the graded models at r0/dx_min = 20 (``run --res 20 --graded 2 --h-mode fixed``:
        graded + variable h, ``--h-mode constant``: graded + one constant h); error = |y_c(3) - 1.0813| / 1.0813
        (Hysing's finest-grid value) and, as a shape measure, |c_min - 0.9013| / 0.9013. Writes
        docs/tables/bubble_speed_accuracy.md and docs/figures/bubble_speed_accuracy.png; and the bubble_3d runs
        (``run --scene bubble_3d --res 5 --t-end 1`` [--graded 2 --h-mode fixed|constant], ``--res 4``) against
        the finest uniform one (no 3D reference series here): docs/tables/bubble_speed_accuracy_3d.md.
    taskset -c 1 python experiments/bubble_study.py stability [--t-end 0.6]
        A TC1-like bubble (r0/dx = 10, mu 10/1, sigma 24.5) at density ratio 1, 10, 100, 1000 (rho_light =
        1000/ratio) x formulation (single: the single-phase terms across the interface; multiphase) x
        uniform / graded 2 + variable h, to t_end; per cell: blow-up (and when), the number of light-phase
        fragments at the end (clusters of light particles closer than 1.5 of their spacing), the largest
        light-phase speed. And the static droplet (``droplet_2d``, uniform start, t = 1.5) at the same ratios
        and formulations: the Laplace jump against sigma/r0 and the largest (spurious) speed over
        sqrt(sigma/(rho r0)). Writes docs/tables/bubble_stability.md.
    taskset -c 1 python experiments/bubble_study.py laplace3d [--res 5 10]
        The static droplet in 3D (``droplet_3d``: a sphere r0 = 0.25, sigma = 1, periodic unit cube) with the 2D
        map's settings (uniform start, c0 = 2, mu 2 / (2 / ratio), t = 1.5, mean jump over t >= 0.75 s) at
        r0/dx = ``--res`` (1:1) and r0/dx = 5 at 10, 100, 1000:1 (multiphase form): the jump against 2 sigma/r0 = 8
        and the spurious speed. Writes docs/tables/bubble_laplace_3d.md.
    taskset -c 1 python experiments/bubble_study.py performance
        Particle-steps/s of hysing_tc2 next to taylor_green at the same particle count (rollouts of fixed
        steps, compile excluded, three interleaved rounds, medians), and a 3D double bubble of >= 200k particles
        (a few steps: time per step, peak memory). Writes docs/tables/bubble_performance.md.
"""

from __future__ import annotations

import argparse
import glob
import os
import resource
import sys
import time

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from validate_bubble import quantities as _run_info  # noqa: E402
from validate_lib import FIGURES, ROOT, RUNS, md_table  # noqa: E402

TABLES = os.path.join(ROOT, "docs", "tables")
Y3, CMIN = 1.0813, 0.9013


def _write(name, text, command):
    os.makedirs(TABLES, exist_ok=True)
    from validate_lib import environment

    with open(os.path.join(TABLES, f"{name}.md"), "w") as f:
        f.write(f"<!-- written by `{command}`; do not edit by hand -->\n{text.rstrip()}\n\nCommand: `{command}` "
                f"({environment()}).\n")
    print(f"wrote docs/tables/{name}.md")


def speed_accuracy(a):
    import matplotlib
    from validate_bubble import parse_tag

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows, pts = [], {}
    for path in sorted(glob.glob(os.path.join(RUNS, "bubble", "hysing_tc1_r*", "*.h5"))):
        tag = os.path.basename(os.path.dirname(path))
        d, info = _run_info(path)
        variant = parse_tag(tag)[2]
        graded = variant.startswith("_g")
        formulation = variant.split("_", 3)[3] if graded and variant.count("_") >= 3 else ("" if graded else variant[1:])
        if d["time"][-1] < 2.999 or ("_" + formulation if formulation else "") != a.variant:
            continue  # one formulation per chart (``--variant``: the tag's suffix, "" = the scene's defaults)
        model = "uniform" if not graded else ("graded + variable h" if "_fixed" in variant else
                                              "graded + constant h")
        y3 = float(np.interp(3.0, d["time"], d["bubble_centroid"][:, 1]))
        cmin = float(np.nanmin(d["bubble_circularity"]))
        e_y, e_c = abs(y3 - Y3) / Y3 * 100, abs(cmin - CMIN) / CMIN * 100
        rows.append([tag, model, info["n_fluid"], info["steps"], info["cpu_time"], y3, e_y, cmin, e_c])
        pts.setdefault(model, []).append((info["cpu_time"], e_y, e_c, tag))
    uni = sorted(pts.get("uniform", []))
    ref_rows = []
    for model in ("graded + variable h", "graded + constant h"):
        for cpu, e_y, e_c, tag in pts.get(model, []):
            same = [u for u in uni if parse_tag(u[3])[1] == parse_tag(tag)[1]]
            if same:
                ref_rows.append([tag, model, cpu / same[0][0], e_y, same[0][1]])
    fig, ax = plt.subplots(1, 2, figsize=(11, 4))
    for model, mk in (("uniform", "o-"), ("graded + variable h", "s"), ("graded + constant h", "^")):
        p = sorted(pts.get(model, []))
        if p:
            ax[0].loglog([q[0] for q in p], [q[1] for q in p], mk, label=model)
            ax[1].loglog([q[0] for q in p], [q[2] for q in p], mk, label=model)
    for k, t in enumerate(("error of y_c(3) %", "error of c_min %")):
        ax[k].set_xlabel("CPU time s (one core)")
        ax[k].set_ylabel(t)
        ax[k].grid(True, which="both", alpha=0.3)
    ax[0].legend()
    fig.suptitle("Hysing TC1: error against CPU time")
    fig.tight_layout()
    fig.savefig(os.path.join(FIGURES, "bubble_speed_accuracy.png"), dpi=110)
    text = md_table(["run", "model", "fluid", "steps", "CPU s", "y_c(3)", "y_c(3) err %", "c_min", "c_min err %"], rows)
    text += "\n\nGraded runs against the uniform run at the same dx(_min):\n\n" + md_table(
        ["run", "model", "CPU / uniform CPU", "y_c(3) err %", "uniform y_c(3) err %"], ref_rows)
    command = "python experiments/bubble_study.py speed_accuracy" + (f" --variant {a.variant}" if a.variant else "")
    text = (f"Runs of formulation variant {a.variant or 'the scene defaults'} (tag suffix; "
            "`validate_bubble.py run --set ... --suffix`).\n\n" + text)
    _write("bubble_speed_accuracy", text, command)
    speed_accuracy_3d()


T3D = 3.0  # the 3D runs' common end (``validate_bubble.py run --scene bubble_3d ... --t-end 3``)


def speed_accuracy_3d():
    """bubble_3d (no published 3D series here): every run against the finest uniform one at t = T3D, the
    centroid height y_c(T3D) and the rise velocity averaged over the acoustic period at T3D (the ringing
    the 2D table filters the same way), with the CPU time relative to the uniform run at the same dx(_min)."""
    from validate_bubble import acoustic_period, period_average

    runs = {}
    for path in sorted(glob.glob(os.path.join(RUNS, "bubble", "bubble_3d_r*", "*.h5"))):
        tag = os.path.basename(os.path.dirname(path))
        d, info = _run_info(path)
        if not info or d["time"][-1] < T3D - 1e-3 or tag.endswith(("_no_slip", "_symmetric")):
            continue  # the speed-accuracy runs have the scene's free-slip side walls
        t = d["time"]
        v = period_average(t, d["bubble_rise_velocity"], acoustic_period(path))
        runs[tag] = dict(res=float(tag.split("_r")[1].split("_")[0]), info=info,
                         y=float(np.interp(T3D, t, d["bubble_centroid"][:, -1])),
                         v=float(np.interp(T3D, t, v)), vmax=float(np.max(v)),
                         model="uniform" if "_g" not in tag else ("graded + variable h" if tag.endswith("fixed")
                                                                  else "graded + constant h"))
    uniform = {r["res"]: (tag, r) for tag, r in runs.items() if r["model"] == "uniform"}
    if not uniform:
        return
    ref_tag, ref = uniform[max(uniform)]
    rows = []
    for tag, r in sorted(runs.items(), key=lambda kv: (-kv[1]["res"], kv[1]["model"])):
        same = uniform.get(r["res"])
        rise, ref_rise = r["y"] - 0.5, ref["y"] - 0.5  # the bubble starts at z = 0.5
        rows.append([tag, r["model"], r["info"]["n_fluid"], r["info"]["steps"], r["info"]["cpu_time"],
                     r["info"]["cpu_time"] / same[1]["info"]["cpu_time"] if same else float("nan"),
                     r["y"], 100 * (rise - ref_rise) / ref_rise, r["v"], 100 * (r["v"] - ref["v"]) / ref["v"],
                     100 * (r["vmax"] - ref["vmax"]) / ref["vmax"]])
    text = (f"bubble_3d (TC1 fluids in a 1 x 1 x 2 box) to t = {T3D:g}, every run against the finest uniform run "
            f"({ref_tag}): rise = y_c({T3D:g}) - 0.5; v averaged over the box's acoustic period (2H/c0).\n\n" + md_table(
                ["run", "model", "fluid", "steps", "CPU s", "CPU / uniform at the same dx", f"y_c({T3D:g})",
                 "rise vs finest uniform %", f"v({T3D:g})", f"v({T3D:g}) vs finest %", "v_max vs finest %"], rows))
    _write("bubble_speed_accuracy_3d", text, "python experiments/bubble_study.py speed_accuracy")


def _fragments(x, spacing, light):
    from scipy.sparse.csgraph import connected_components
    from scipy.spatial import cKDTree

    xl, sl = x[light], spacing[light]
    if len(xl) == 0:
        return 0
    pairs = cKDTree(xl).query_pairs(1.5 * float(sl.max()), output_type="ndarray")
    import scipy.sparse as sp

    g = sp.coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(len(xl), len(xl)))
    n, labels = connected_components(g, directed=False)
    sizes = np.bincount(labels)
    return int(np.sum(sizes >= 3))  # fragments of 3 or more particles (a lone particle is counted apart)


def _short(stopped) -> str:
    """'ran', or the stop reason up to its first ';' (without the file path)."""
    return "ran" if not stopped else str(stopped).split(";")[0]


def _last_frame(path):
    import h5py

    with h5py.File(path, "r") as f:
        n = f["time"].shape[0]
        return {k: f["particles"][k][n - 1] for k in ("position", "velocity", "material", "kind", "h")}, f["time"][n - 1]


def stability(a):
    import jsph

    out_dir = os.path.join(RUNS, "bubble_stability")
    rows, drows = [], []
    for ratio in (1, 10, 100, 1000):
        for form in ("single", "multiphase"):
            for graded in (1.0, 2.0):
                opts = dict(dx=0.025, rho_light=1000.0 / ratio, formulation=form, t_end=a.t_end)
                if graded > 1:
                    opts.update(graded=graded, h_mode="fixed", nnps="adt")
                scene = jsph.make_scene("hysing_tc1", **opts)
                tag = f"r{ratio}_{form}_g{graded:g}"
                t0 = time.process_time()
                s = jsph.simulate(scene, out=os.path.join(out_dir, tag), progress=False, png=False, n_frames=12)
                cpu = time.process_time() - t0
                fr, t_last = _last_frame(s.h5_path)
                nf = scene.scheme.n_fluid
                light = (fr["material"][:nf] == 1)
                spacing = np.asarray(scene.particles.spacing)[:nf]
                frag = _fragments(fr["position"][:nf], spacing, light)
                vmax = float(np.max(np.linalg.norm(fr["velocity"][:nf][light], axis=1))) if light.any() else 0.0
                rows.append([ratio, form, "uniform" if graded == 1 else "graded 2 + var h", scene.particles.n,
                             _short(s.stopped), float(t_last), frag, vmax, cpu])
                print(rows[-1], flush=True)
        for form in ("single", "multiphase"):
            st, t_end, jump, speed, *_ = _droplet("droplet_2d", ratio, out_dir, f"droplet_r{ratio}_{form}",
                                                  formulation=form)
            drows.append([ratio, form, st, t_end, jump, (jump - 4.0) / 4.0 * 100, speed])
            print(drows[-1], flush=True)
    text = (f"Rising bubble (TC1 set-up, r0/dx = 10, rho_light = 1000/ratio), t_end = {a.t_end} s. 'fragments': "
            "clusters of >= 3 light particles at the end (1 = one bubble).\n\n"
            + md_table(["ratio", "formulation", "model", "particles", "stopped", "t reached", "fragments",
                        "max light speed", "CPU s"], rows)
            + "\n\nStatic droplet (r0 = 0.25, sigma = 1, uniform start, t = 1.5 s, mean jump over t >= 0.75 s; theory "
            "sigma/r0 = 4; spurious speed over sqrt(sigma/(rho_liquid r0)) = 0.063):\n\n"
            + md_table(["ratio", "formulation", "stopped", "t reached", "jump", "jump err %", "max speed / u_cap"],
                       drows))
    _write("bubble_stability", text, f"python experiments/bubble_study.py stability --t-end {a.t_end}")


def _droplet(scene_name, ratio, out_dir, tag, **opts):
    """(stopped, t reached, mean jump over t >= 0.75 s, largest late speed / u_cap, particles, steps, CPU s) of
    one static droplet run with the stability map's settings (uniform start, c0 = 2, mu 2 and 2 / ratio)."""
    import jsph
    from jsph.io.hdf5 import read_diagnostics

    scene = jsph.make_scene(scene_name, rho_light=1000.0 / ratio, quiet_start=False, c0=2.0, c0_light=0.0,
                            mu_liquid=2.0, mu_light=2.0 / ratio, t_end=1.5, **opts)
    t0 = time.process_time()
    s = jsph.simulate(scene, out=os.path.join(out_dir, tag), progress=False, png=False, n_frames=15)
    cpu = time.process_time() - t0
    d = read_diagnostics(s.h5_path)
    late = d["time"] >= 0.75
    jump = float(np.mean(d["laplace_jump"][late])) if late.any() else float("nan")
    u_cap = np.sqrt(1.0 / (1000.0 * 0.25))
    speed = float(np.max(d["max_speed"][late])) / u_cap if late.any() else float("nan")
    return _short(s.stopped), float(d["time"][-1]), jump, speed, scene.particles.n, s.n_steps, cpu


def laplace3d(a):
    out_dir = os.path.join(RUNS, "bubble_laplace_3d")
    theory = 2.0 / 0.25
    rows = []
    cases = [(1, r) for r in a.res] + [(ratio, 5.0) for ratio in (10, 100, 1000)]
    for ratio, res in cases:
        st, t_end, jump, speed, n, steps, cpu = _droplet("droplet_3d", ratio, out_dir, f"r{ratio}_res{res:g}",
                                                         dx=0.25 / res)
        rows.append([ratio, res, n, steps, st, t_end, jump, (jump - theory) / theory * 100, speed, cpu])
        print(rows[-1], flush=True)
    text = ("Static droplet in 3D (`droplet_3d`: r0 = 0.25, sigma = 1, periodic unit cube, multiphase form), the "
            "2D map's settings (uniform start, c0 = 2, mu_liquid = 2, mu_light = 2 / ratio, t = 1.5 s, mean jump "
            "over t >= 0.75 s); theory 2 sigma / r0 = 8; spurious speed over sqrt(sigma / (rho_liquid r0)) = 0.063; "
            "CPU: process time of the whole run.\n\n"
            + md_table(["ratio", "r0/dx", "particles", "steps", "stopped", "t reached", "jump", "jump err %",
                        "max speed / u_cap", "CPU s"], rows))
    _write("bubble_laplace_3d", text, "python experiments/bubble_study.py laplace3d --res "
           + " ".join(f"{r:g}" for r in a.res))


def _rate(scene, n_steps, rounds=3):
    import jax

    import jsph

    fn = jsph.make_rollout(scene, n_steps, time_step=jsph.integrator.FixedStep(float(scene.dt)))
    f = jax.jit(lambda p: fn(p).final.position)
    jax.block_until_ready(f(scene.params))
    times = []
    for _ in range(rounds):
        t0 = time.process_time()
        jax.block_until_ready(f(scene.params))
        times.append(time.process_time() - t0)
    return times


def performance(a):
    import jsph

    rows = []
    tc2 = jsph.make_scene("hysing_tc2")
    n = tc2.particles.n
    # the single-phase step of the earlier tables: symmetric pressure, plain viscosity (the default since
    # session 16 adds the corrected viscosity's moment pass, which would flatter the ratio)
    from jsph.scenes.taylor_green import PREVIOUS_DEFAULT

    tgv = jsph.make_scene("taylor_green", dx=1.0 / round(np.sqrt(n)), **PREVIOUS_DEFAULT)
    res = {"hysing_tc2": [], "taylor_green": []}
    for _ in range(3):  # interleaved rounds, three timed rollouts each (the host's load moves single ones by 2x)
        res["hysing_tc2"] += _rate(tc2, a.steps, 3)
        res["taylor_green"] += _rate(tgv, a.steps, 3)
    med = {}
    for name, sc in (("hysing_tc2", tc2), ("taylor_green", tgv)):
        t = float(np.median(res[name]))  # median of 9
        med[name] = sc.particles.n * a.steps / t
        rows.append([name, sc.particles.n, a.steps, t, med[name] / 1e6])
    text = md_table(["scene", "particles", "steps", "CPU s (median of 9)", "M particle-steps/s"], rows)
    text += (f"\n\nA multiphase step costs {med['taylor_green'] / med['hysing_tc2']:.2f}x a single-phase step "
             "per particle (target <= 1.6x).")
    # graded vs uniform cost per step at the same dx_min (TC1, r0/dx = 20; the same fixed dt: the graded model's
    # finest particles set the step as the uniform model's do), interleaved rounds
    uni = jsph.make_scene("hysing_tc1", dx=0.0125)
    gra = jsph.make_scene("hysing_tc1", dx=0.0125, graded=2.0, h_mode="fixed", nnps="adt")
    gc = {"uniform": [], "graded": []}
    for _ in range(3):
        gc["uniform"] += _rate(uni, a.steps, 1)
        gc["graded"] += _rate(gra, a.steps, 1)
    tu, tg = float(np.median(gc["uniform"])), float(np.median(gc["graded"]))
    text += ("\n\nGraded vs uniform, hysing_tc1 at r0/dx(_min) = 20, the same fixed dt, "
             f"{a.steps} steps, medians of 3 interleaved rounds:\n\n" + md_table(
                 ["model", "particles", "CPU s", "us / particle-step", "CPU / uniform"],
                 [["uniform", uni.particles.n, tu, tu / (uni.particles.n * a.steps) * 1e6, 1.0],
                  ["graded 2 + variable h (adt)", gra.particles.n, tg, tg / (gra.particles.n * a.steps) * 1e6,
                   tg / tu]]))
    if not a.skip_3d:
        scene = jsph.make_scene("double_bubble_3d", dx=a.dx_3d)
        t0, w0 = time.process_time(), time.perf_counter()
        s = jsph.simulate(scene, out=os.path.join(RUNS, "bubble_3d_big"), progress=False, png=False,
                          t_end=a.steps_3d * scene.dt, n_frames=1)
        cpu, wall = time.process_time() - t0, time.perf_counter() - w0
        peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1e6
        text += ("\n\n3D double bubble: " + md_table(
            ["particles", "fluid", "steps", "wall s", "CPU s", "compile s", "stepping s / step", "peak RSS GB"],
            [[scene.particles.n, scene.scheme.n_fluid, s.n_steps, wall, cpu, s.compile_time,
              (s.stepping_time - s.compute_compile_time) / max(s.n_steps, 1), peak]]))
    _write("bubble_performance", text, "python experiments/bubble_study.py performance")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("mode", choices=("speed_accuracy", "stability", "laplace3d", "performance"))
    ap.add_argument("--t-end", type=float, default=0.6)
    ap.add_argument("--steps", type=int, default=200)
    ap.add_argument("--variant", default="", help="speed_accuracy: the TC1 runs' formulation (tag suffix, e.g. "
                    "_laplacian_top; default: the scene's defaults, no suffix)")
    ap.add_argument("--skip-3d", action="store_true")
    ap.add_argument("--dx-3d", type=float, default=0.02)
    ap.add_argument("--steps-3d", type=int, default=10)
    ap.add_argument("--res", type=float, nargs="+", default=[5.0, 10.0], help="laplace3d: r0/dx of the 1:1 droplets")
    a = ap.parse_args(argv)
    {"speed_accuracy": speed_accuracy, "stability": stability, "laplace3d": laplace3d,
     "performance": performance}[a.mode](a)


if __name__ == "__main__":
    main()
