"""Demonstration: the h ratio that minimises the Taylor-Green decay error, by gradient descent and by a
brute-force sweep computed as ONE batched run.

    python experiments/calibrate_tgv.py                 # dx = 1/16, t = 0.2, sweep 0.9:2.0 step 0.025
    python experiments/calibrate_tgv.py --dx 0.05 --t-end 0.1 --step 0.05 --iterations 15

Loss (jsph.calibration.AnalyticTarget, taylor_green): mean over every step n of
(E_n / (E_0 exp(-16 pi^2 t_n / Re)) - 1)^2, E the fluid kinetic energy (Re = 100).
Writes docs/tables/calib_tgv_sweep.csv, docs/tables/calib_tgv_history.{json,csv},
docs/tables/calib_tgv_summary.md and docs/figures/calib_tgv.png.
"""

from __future__ import annotations

import _timing_env  # noqa: F401,I001  (first: no persistent compilation cache in timed runs)

import argparse
import json
import os
import time

import jax
import numpy as np

import jsph
from jsph.calibration import AnalyticTarget


def parabola_min(x, y, k):
    """Vertex of the parabola through the sweep minimum k and its neighbours (k itself at the edge)."""
    if 0 < k < len(x) - 1 and np.all(np.isfinite(y[k - 1:k + 2])):
        c = np.polyfit(x[k - 1:k + 2], y[k - 1:k + 2], 2)
        if c[0] > 0:
            return float(-c[1] / (2 * c[0]))
    return float(x[k])


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--dx", type=float, default=1 / 16)
    ap.add_argument("--t-end", type=float, default=0.2)
    ap.add_argument("--h-min", type=float, default=0.9)
    ap.add_argument("--h-max", type=float, default=2.0)
    ap.add_argument("--step", type=float, default=0.025)
    ap.add_argument("--iterations", type=int, default=25)
    ap.add_argument("--init", type=float, nargs="+", default=[1.23, 1.0])
    ap.add_argument("--dtype", default="float32")
    ap.add_argument("--tables", default="docs/tables")
    ap.add_argument("--figures", default="docs/figures")
    a = ap.parse_args()
    os.makedirs(a.tables, exist_ok=True)
    os.makedirs(a.figures, exist_ok=True)

    scene = jsph.make_scene("taylor_green", dx=a.dx, t_end=a.t_end, dtype=a.dtype)
    n = scene.n_steps
    target = AnalyticTarget.for_scene(scene)
    print(f"taylor_green dx={scene.options['dx']:.4g}: {scene.n_particles} particles, dt={scene.dt:.4g}, "
          f"{n} steps to t={n * scene.dt:.4g}")

    # --- brute force: one batched run over the whole sweep --------------------------------------
    hs = np.round(np.arange(a.h_min, a.h_max + 1e-9, a.step), 6)
    t0 = time.perf_counter()
    out = jsph.run_batch(scene, jsph.sweep(scene.params, h_ratio=hs), n, capacity_h_ratio=a.h_max,
                         raise_on_error=False)
    loss = np.asarray(jax.vmap(lambda o: target(o, scene.particles))(out), np.float64)
    t_sweep = time.perf_counter() - t0
    ok = (np.asarray(out.overflow) == 0) & (np.asarray(out.bad) == 0) & np.isfinite(loss)
    loss = np.where(ok, loss, np.nan)
    k = int(np.nanargmin(loss))
    h_sweep = parabola_min(hs, loss, k)
    print(f"sweep: {len(hs)} members in one run_batch, {t_sweep:.1f} s (incl. compile); min at h={hs[k]} "
          f"(loss {loss[k]:.4e}), parabola {h_sweep:.4f}; flagged: {hs[~ok].tolist()}")
    with open(os.path.join(a.tables, "calib_tgv_sweep.csv"), "w") as f:
        f.write("h_ratio,loss,overflow,bad\n")
        f.writelines(f"{h},{lo},{int(o)},{int(b)}\n" for h, lo, o, b in zip(hs, loss, np.asarray(out.overflow), np.asarray(out.bad)))

    # --- gradient-based calibration from each start -------------------------------------------
    runs = []
    for h0 in a.init:
        t0 = time.perf_counter()
        res = jsph.calibrate(scene, "h_ratio", "analytic", iterations=a.iterations, init={"h_ratio": h0},
                             progress=False)
        wall = time.perf_counter() - t0
        runs.append((h0, res, wall))
        print(f"calibrate from {h0}: h={res.values['h_ratio']:.4f} loss {res.loss:.4e} "
              f"({len(res.history)} evaluations, {wall:.1f} s incl. compile)")
    stem = os.path.join(a.tables, "calib_tgv_history")
    hist = {f"from_{h0}": res.history for h0, res, _ in runs}
    with open(stem + ".json", "w") as f:
        json.dump({"scene": "taylor_green", "dx": scene.options["dx"], "t_end": n * scene.dt, "n_steps": n,
                   "loss": "mean_n (E_n/(E_0 exp(-16 pi^2 t_n/Re)) - 1)^2", "runs": hist}, f, indent=1)
    with open(stem + ".csv", "w") as f:
        f.write("start,iteration,h_ratio,loss,grad_h_ratio,seconds\n")
        for h0, res, _ in runs:
            f.writelines(f"{h0},{r['iteration']},{r['params']['h_ratio']},{r['loss']},{r['grads']['h_ratio']},"
                        f"{r['seconds']:.3f}\n" for r in res.history)

    # --- figure ---------------------------------------------------------------------------------
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(1, 2, figsize=(10, 3.8))
    ax[0].semilogy(hs, loss, "s-", ms=3, color="0.4", label=f"batched sweep ({len(hs)} members, one run)")
    for h0, res, _ in runs:
        xs = [r["params"]["h_ratio"] for r in res.history]
        ax[0].semilogy(xs, [r["loss"] for r in res.history], "o-", ms=3, lw=0.8, label=f"calibrate from {h0}")
        ax[1].plot([r["iteration"] for r in res.history], xs, "o-", ms=3, label=f"from {h0}")
    ax[0].axvline(h_sweep, color="k", ls="--", lw=0.8, label=f"sweep minimum {h_sweep:.3f}")
    ax[0].set_xlabel("h_ratio")
    ax[0].set_ylabel("decay error (loss)")
    ax[0].legend(fontsize=7)
    ax[1].axhline(h_sweep, color="k", ls="--", lw=0.8)
    ax[1].set_xlabel("iteration")
    ax[1].set_ylabel("h_ratio")
    ax[1].legend(fontsize=7)
    fig.suptitle(f"Taylor-Green Re=100, dx={scene.options['dx']:.4g}, t={n * scene.dt:.3g}: kinetic-energy decay error")
    fig.tight_layout()
    fig.savefig(os.path.join(a.figures, "calib_tgv.png"), dpi=120)

    with open(os.path.join(a.tables, "calib_tgv_summary.md"), "w") as f:
        f.write(f"Taylor-Green Re = 100, dx = {scene.options['dx']:.4g} ({scene.n_particles} particles), {n} steps "
                f"(t = {n * scene.dt:.4g}), {a.dtype}; command: `python experiments/calibrate_tgv.py`\n\n")
        f.write(f"* brute-force sweep: {len(hs)} values of h_ratio in [{a.h_min}, {a.h_max}] (step {a.step}) in ONE "
                f"`run_batch` call, {t_sweep:.1f} s including compilation; minimum at h_ratio = {hs[k]} "
                f"(loss {loss[k]:.4e}), parabola through its neighbours: {h_sweep:.4f}; blown-up or flagged "
                f"members: {hs[~ok].tolist() or 'none'}\n")
        for h0, res, wall in runs:
            f.write(f"* calibrate from h_ratio = {h0}: {res.values['h_ratio']:.4f} (loss {res.loss:.4e}), "
                    f"{len(res.history)} loss+gradient evaluations, {wall:.1f} s including compilation; "
                    f"|difference to the sweep minimum| = {abs(res.values['h_ratio'] - h_sweep):.4f}\n")


if __name__ == "__main__":
    main()
