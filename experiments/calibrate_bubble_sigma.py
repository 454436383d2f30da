"""Twin calibration of the surface tension from a rising bubble's centroid series.

    taskset -c 1 python experiments/calibrate_bubble_sigma.py [--steps 400] [--iterations 12]

The target is the light-phase centroid y_c(t) of a hysing_tc1 run (r0/dx = 5, float64, fixed dt) with
Hysing's sigma = 24.5; ``jsph.calibrate`` starts from sigma = 12 and 50 and fits ``surface_tension`` by
gradient through the rollout (``CentroidSeriesTarget``, frames every 20 steps). Writes
docs/tables/validation_calib_bubble_sigma.md.
"""

from __future__ import annotations

import argparse
import os
import sys
import time

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from validate_lib import md_table, write_table  # noqa: E402


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--steps", type=int, default=400)
    ap.add_argument("--iterations", type=int, default=12)
    a = ap.parse_args(argv)
    import jax

    jax.config.update("jax_enable_x64", True)
    import jsph
    from jsph.calibration import CentroidSeriesTarget
    from jsph.calibration._bubble_target import light_centroid

    scene = jsph.make_scene("hysing_tc1", dx=0.05, dtype="float64", time_step="fixed")
    every = 20
    out = jsph.rollout(scene, n_steps=a.steps, save_every=every)
    nf = scene.scheme.n_fluid
    t = np.asarray(out.frames.time)
    y = np.asarray(light_centroid(out.frames, nf))
    target = CentroidSeriesTarget("twin: y_c at sigma 24.5", t, y, nf, every)
    rows = []
    for start in (12.0, 50.0):
        t0 = time.process_time()
        res = jsph.calibrate(scene.with_params(surface_tension=start), {"surface_tension": (2.0, 200.0)}, target,
                             n_steps=a.steps, iterations=a.iterations, learning_rate=0.3, progress=False,
                             checkpoint_every=20)
        cpu = time.process_time() - t0
        s = float(np.ravel(res.values["surface_tension"])[0])
        rows.append([start, s, (s - 24.5) / 24.5 * 100, res.history[0]["loss"], res.loss, a.iterations, cpu])
        print(rows[-1], flush=True)
    text = (f"Twin experiment: hysing_tc1, r0/dx = 5, float64, fixed dt, {a.steps} steps "
            f"(t = {t[-1]:.3f} s), target y_c(t) of the sigma = 24.5 run every {every} steps; bounds [2, 200].\n\n"
            + md_table(["start sigma", "fitted sigma", "error %", "first loss", "final loss", "iterations",
                        "CPU s"], rows))
    write_table("calib_bubble_sigma", text, "python experiments/calibrate_bubble_sigma.py")


if __name__ == "__main__":
    main()
