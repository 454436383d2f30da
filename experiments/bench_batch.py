"""Throughput of a batch of small simulations in one vmapped jit vs the same runs one after another.

    python experiments/bench_batch.py                     # 16 x TGV dx=1/45 (2025 particles), 200 steps
    python experiments/bench_batch.py --batch 16 --dx 0.0222 --steps 200

The 16 members differ in viscosity (Re from 80 to 120), so every member has the same neighbour
capacity and the sequential baseline runs the very same compiled rollout 16 times (compiled once,
warm). Batched: ``jsph.run_batch`` on one device, and sharded over ``--devices`` host devices
(``XLA_FLAGS=--xla_force_host_platform_device_count``; a subprocess, because the device count is
fixed when JAX starts). Best of ``--reps``; sequential and batched alternate so load from other jobs
hits both. Writes docs/tables/batch_throughput.{csv,md}.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time


def worker(a):
    import jax
    import numpy as np

    import jsph
    from jsph.batch import run_batch, sweep

    scene = jsph.make_scene("taylor_green", dx=a.dx)
    re = np.linspace(80.0, 120.0, a.batch)
    pb = sweep(scene.params, viscosity=float(scene.params.rho0[0]) / re)
    fn = jsph.make_rollout(scene, a.steps)
    members = [jsph.batch.take(pb, i, scene.params) for i in range(a.batch)]
    mesh = True if jax.device_count() > 1 else None

    def sequential():
        outs = [fn(p) for p in members]
        jax.block_until_ready(outs)
        return outs

    def batched():
        out = run_batch(scene, pb, a.steps, mesh=mesh, raise_on_error=False)
        jax.block_until_ready(out)
        return out

    t0 = time.perf_counter()
    seq = sequential()
    t_seq_first = time.perf_counter() - t0
    t0 = time.perf_counter()
    bat = batched()
    t_bat_first = time.perf_counter() - t0
    # the same results (round-off: the batch rebuilds its lists whenever any member needs it)
    err = max(float(np.max(np.abs(np.asarray(bat.final.velocity[i]) - np.asarray(seq[i].final.velocity))))
              for i in range(a.batch))
    t_seq, t_bat = float("inf"), float("inf")
    for _ in range(a.reps):
        t0 = time.perf_counter()
        sequential()
        t_seq = min(t_seq, time.perf_counter() - t0)
        t0 = time.perf_counter()
        batched()
        t_bat = min(t_bat, time.perf_counter() - t0)
    ps = scene.n_particles * a.steps * a.batch
    res = {"devices": jax.device_count(), "batch": a.batch, "n_particles": scene.n_particles, "steps": a.steps,
           "K": int(fn.nbrs.max_neighbors), "sequential_s": round(t_seq, 3), "batched_s": round(t_bat, 3),
           "speedup": round(t_seq / t_bat, 2), "sequential_Mps": round(ps / t_seq / 1e6, 3),
           "batched_Mps": round(ps / t_bat / 1e6, 3), "first_call_sequential_s": round(t_seq_first, 1),
           "first_call_batched_s": round(t_bat_first, 1), "max_velocity_difference": err,
           "rebuilds_batched": int(np.asarray(bat.info.rebuilt[0]).sum()),
           "rebuilds_member0_alone": int(np.asarray(seq[0].info.rebuilt).sum()), "load": os.getloadavg()[0]}
    print("RESULT " + json.dumps(res), flush=True)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--batch", type=int, default=16)
    ap.add_argument("--dx", type=float, default=1 / 45)
    ap.add_argument("--steps", type=int, default=200)
    ap.add_argument("--reps", type=int, default=2)
    ap.add_argument("--devices", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--out", default="docs/tables/batch_throughput")
    ap.add_argument("--worker", action="store_true")
    a = ap.parse_args()
    if a.worker:
        return worker(a)
    rows = []
    for d in a.devices:
        env = {**os.environ, "XLA_FLAGS": f"--xla_force_host_platform_device_count={d}"}
        cmd = [sys.executable, __file__, "--worker", "--batch", str(a.batch), "--dx", str(a.dx), "--steps",
               str(a.steps), "--reps", str(a.reps)]
        r = subprocess.run(cmd, capture_output=True, text=True, env=env)
        line = [ln for ln in r.stdout.splitlines() if ln.startswith("RESULT ")]
        if r.returncode or not line:
            print(r.stderr[-4000:], file=sys.stderr)
            raise SystemExit(f"worker with {d} devices failed")
        rows.append(json.loads(line[0][7:]))
        print(rows[-1], flush=True)
    os.makedirs(os.path.dirname(a.out), exist_ok=True)
    cols = list(rows[0])
    with open(a.out + ".csv", "w") as f:
        f.write(",".join(cols) + "\n")
        for r in rows:
            f.write(",".join(str(r[c]) for c in cols) + "\n")
    with open(a.out + ".md", "w") as f:
        f.write(f"{a.batch} Taylor-Green runs of {rows[0]['n_particles']} particles (K = {rows[0]['K']}), "
                f"{a.steps} steps, float32, viscosity varied; 2-core shared CPU.\n\n")
        f.write("| host devices | 16 sequential [s] | batched [s] | speed-up | sequential [M particle-steps/s] | "
                "batched [M particle-steps/s] | max |dv| batched vs sequential |\n|---|---|---|---|---|---|---|\n")
        for r in rows:
            f.write(f"| {r['devices']} | {r['sequential_s']} | {r['batched_s']} | {r['speedup']} | "
                    f"{r['sequential_Mps']} | {r['batched_Mps']} | {r['max_velocity_difference']:.2e} |\n")
    print("wrote", a.out + ".csv", a.out + ".md")


if __name__ == "__main__":
    main()
