"""Demonstration: separate h ratios for the fine and coarse levels of a graded (particle diffusion)
model, by gradient descent and by a brute-force grid computed as ONE batched run.

    python experiments/calibrate_h_levels.py                       # graded 4, dx_min = H/16, t = 0.3 s
    python experiments/calibrate_h_levels.py --graded 3 --t-end 0.1 --step 0.2 --iterations 10   # smoke

Scene: the hydrostatic tank (depth H = 1), fine at every face of the water block and coarse inside
(``graded``), ``h_ratio = (fine, coarse)`` interpolated log-linearly in the particle spacing
(jsph.physics.smoothing_length.h_ratio_field). Loss (jsph.calibration.AnalyticTarget, hydrostatic):
mean square of (p - rho0 g (H - y)) / (rho0 g H) over the interior fluid at the final time.
Writes docs/tables/calib_h_levels_grid.csv, docs/tables/calib_h_levels_summary.md and
docs/figures/calib_h_levels.png.
"""

from __future__ import annotations

import _timing_env  # noqa: F401,I001  (first: no persistent compilation cache in timed runs)

import argparse
import os
import time

import jax
import numpy as np

import jsph
from jsph.calibration import AnalyticTarget


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--graded", type=float, default=4.0)
    ap.add_argument("--dx", type=float, default=1 / 16)
    ap.add_argument("--t-end", type=float, default=0.3)
    ap.add_argument("--h-min", type=float, default=1.0)
    ap.add_argument("--h-max", type=float, default=1.8)
    ap.add_argument("--step", type=float, default=0.1)
    ap.add_argument("--iterations", type=int, default=25)
    ap.add_argument("--lr", type=float, default=0.1)
    ap.add_argument("--dtype", default="float32")
    ap.add_argument("--tables", default="docs/tables")
    ap.add_argument("--figures", default="docs/figures")
    a = ap.parse_args()
    os.makedirs(a.tables, exist_ok=True)
    os.makedirs(a.figures, exist_ok=True)

    scene = jsph.make_scene("hydrostatic", graded=a.graded, dx=a.dx, t_end=a.t_end, dtype=a.dtype,
                            h_ratio_coarse=1.23)
    n = scene.n_steps
    nf = scene.scheme.n_fluid
    sp = np.asarray(scene.particles.spacing)[:nf]
    target = AnalyticTarget.for_scene(scene)
    head = (f"hydrostatic graded {a.graded:g} (fluid spacing {sp.min():.4g}..{sp.max():.4g}, attained ratio "
            f"{sp.max() / sp.min():.2f}): {scene.n_particles} particles ({nf} fluid), dt={scene.dt:.4g}, {n} steps "
            f"to t={n * scene.dt:.4g}")
    print(head)

    # --- brute force: the whole (fine, coarse) grid in one batched run ---------------------------
    hs = np.round(np.arange(a.h_min, a.h_max + 1e-9, a.step), 6)
    pairs = np.array([(f, c) for f in hs for c in hs])
    t0 = time.perf_counter()
    batch = jsph.sweep(scene.params, h_ratio=pairs)
    res = jsph.run_batch(scene, batch, n, capacity_h_ratio=float(a.h_max), raise_on_error=False)
    losses = np.asarray(jax.vmap(lambda o: target(o, scene.particles))(res), np.float64)
    ok = (np.asarray(res.overflow) == 0) & (np.asarray(res.bad) == 0) & np.isfinite(losses)
    losses = np.where(ok, losses, np.nan)
    t_grid = time.perf_counter() - t0
    k = int(np.nanargmin(losses))
    grid_best = pairs[k]
    print(f"grid {len(hs)}x{len(hs)} = {len(pairs)} members in one run_batch: {t_grid:.1f} s; minimum at "
          f"(fine, coarse) = ({grid_best[0]:.3g}, {grid_best[1]:.3g}), loss {losses[k]:.4e}; "
          f"{int(np.sum(~ok))} members flagged (overflow or blow-up)")
    with open(os.path.join(a.tables, "calib_h_levels_grid.csv"), "w") as f:
        f.write("h_fine,h_coarse,loss\n")
        for (hf, hc), l in zip(pairs, losses):
            f.write(f"{hf:.6g},{hc:.6g},{l:.8g}\n")

    # --- gradient descent from the seed's 1.23 on both levels ------------------------------------
    t0 = time.perf_counter()
    cal = jsph.calibrate(scene, "h_ratio", target, n_steps=n, iterations=a.iterations, learning_rate=a.lr,
                         progress=True, bounds={"h_ratio": (a.h_min - 0.1, a.h_max + 0.2)})
    t_cal = time.perf_counter() - t0
    got = np.asarray(cal.values["h_ratio"])
    path = np.array([np.atleast_1d(r["params"]["h_ratio"]) for r in cal.history])
    print(f"calibrate from (1.23, 1.23): ({got[0]:.4f}, {got[1]:.4f}), loss {cal.loss:.4e}, "
          f"{len(cal.history)} evaluations, {t_cal:.1f} s")
    base = float(losses[np.argmin(np.abs(pairs - [1.2, 1.2]).sum(1))])

    lines = ["# Two-level h ratio on a graded hydrostatic tank (`python experiments/calibrate_h_levels.py`)", "",
             head + ".", "", "| method | (h_fine, h_coarse) | loss | wall time [s] |", "|---|---|---|---|",
             f"| grid {len(hs)}x{len(hs)}, step {a.step:g}, one run_batch | ({grid_best[0]:.3g}, {grid_best[1]:.3g}) | "
             f"{losses[k]:.4e} | {t_grid:.1f} |",
             f"| calibrate (Adam, lr {a.lr:g}, {a.iterations} it.) from (1.23, 1.23) | ({got[0]:.4f}, {got[1]:.4f}) | "
             f"{cal.loss:.4e} | {t_cal:.1f} |",
             f"| grid point (1.2, 1.2) (one ratio) | (1.2, 1.2) | {base:.4e} | - |", "",
             f"Distance of the calibrated pair to the grid minimum: |d fine| = {abs(got[0] - grid_best[0]):.3f}, "
             f"|d coarse| = {abs(got[1] - grid_best[1]):.3f} (grid step {a.step:g}).", ""]
    with open(os.path.join(a.tables, "calib_h_levels_summary.md"), "w") as f:
        f.write("\n".join(lines))
    print("\n".join(lines))

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(5.5, 4.5))
    z = losses.reshape(len(hs), len(hs)).T  # rows: coarse, cols: fine
    im = ax.pcolormesh(hs, hs, np.log10(z), shading="nearest", cmap="viridis")
    fig.colorbar(im, ax=ax, label="log10 loss")
    ax.plot(path[:, 0], path[:, 1], "w.-", lw=1, ms=4, label="calibrate (Adam)")
    ax.plot([grid_best[0]], [grid_best[1]], "r*", ms=12, label="grid minimum")
    ax.set_xlabel("h/dx at the finest level")
    ax.set_ylabel("h/dx at the coarsest level")
    ax.set_title(f"graded hydrostatic tank (ratio {a.graded:g}), final pressure error")
    ax.legend(loc="upper left", fontsize=8)
    fig.tight_layout()
    fig.savefig(os.path.join(a.figures, "calib_h_levels.png"), dpi=120)
    print("wrote", os.path.join(a.figures, "calib_h_levels.png"))


if __name__ == "__main__":
    jax.config.update("jax_enable_x64", False)
    main()
