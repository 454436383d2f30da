"""Throughput of a batch of small simulations in one vmapped jit vs the same runs one after another.

    python experiments/bench_batch.py                     # 16 x TGV dx=1/45 (2025 particles), 200 steps
    python experiments/bench_batch.py --batch 16 --dx 0.0222 --steps 200

The 16 members differ in viscosity (Re from 80 to 120), so every member has the same neighbour
capacity and the sequential baseline runs the very same compiled rollout 16 times (compiled once,
warm). Batched: ``jsph.run_batch`` on one device, and sharded over ``--devices`` host devices
(``XLA_FLAGS=--xla_force_host_platform_device_count``; a subprocess, because the device count is
fixed when JAX starts), and in groups of ``--chunk`` members (``run_batch(chunk=...)``; "auto", the
default, is one member at a time on CPU; "vmap" is ``chunk=None``, the whole batch at once). Best of
``--reps``; the variants alternate so load from other jobs hits all of them. Velocity differences to the
sequential runs are reported after 20 steps and at the end. Writes docs/tables/batch_throughput.{csv,md}.
"""

from __future__ import annotations

import _timing_env  # noqa: F401,I001  (first: no persistent compilation cache in timed runs)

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
    from jsph.run.batch import run_batch, sweep

    scene = jsph.make_scene("taylor_green", dx=a.dx)
    re = np.linspace(80.0, 120.0, a.batch)
    pb = sweep(scene.params, viscosity=float(scene.params.rho0[0]) / re)
    se = 20 if a.steps % 20 == 0 else None
    fn = jsph.make_rollout(scene, a.steps, save_every=se)
    members = [jsph.run.batch.take(pb, i, scene.params) for i in range(a.batch)]
    sharded = jax.device_count() > 1

    def sequential():
        outs = [fn(p) for p in members]
        jax.block_until_ready(outs)
        return outs

    def batched(chunk):
        out = run_batch(scene, pb, a.steps, mesh=True if sharded else None, raise_on_error=False, chunk=chunk,
                        save_every=se)
        jax.block_until_ready(out)
        return out

    variants = {"sequential": sequential, ("vmap sharded" if sharded else "vmap"): lambda: batched(None),
                ("auto sharded" if sharded else "auto (chunk 1 on CPU)"): lambda: batched("auto")}
    if not sharded:
        variants[f"chunk {a.chunk}"] = lambda: batched(a.chunk)
    first, best, outs = {}, {}, {}
    for name, f in variants.items():
        t0 = time.perf_counter()
        outs[name] = f()
        first[name] = time.perf_counter() - t0
    for _ in range(a.reps):
        for name, f in variants.items():
            t0 = time.perf_counter()
            f()
            best[name] = min(best.get(name, float("inf")), time.perf_counter() - t0)
    seq = outs["sequential"]
    ps = scene.n_particles * a.steps * a.batch
    rows = []
    for name in variants:
        row = {"devices": jax.device_count(), "variant": name, "batch": a.batch, "n_particles": scene.n_particles,
               "steps": a.steps, "K": int(fn.nbrs.max_neighbors), "seconds": round(best[name], 3),
               "speedup_vs_sequential": round(best["sequential"] / best[name], 2),
               "M_particle_steps_per_s": round(ps / best[name] / 1e6, 3), "first_call_s": round(first[name], 1),
               "load": round(os.getloadavg()[0], 1)}
        if name != "sequential":
            o = outs[name]
            dv = [np.max(np.abs(np.asarray(o.frames.velocity[i]) - np.asarray(seq[i].frames.velocity)), axis=(1, 2))
                  for i in range(a.batch)]
            row["max_dv_step20"] = float(max(d[1] for d in dv))
            row["max_dv_final"] = float(max(d[-1] for d in dv))
        rows.append(row)
    print("RESULT " + json.dumps(rows), flush=True)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--batch", type=int, default=16)
    ap.add_argument("--dx", type=float, default=1 / 45)
    ap.add_argument("--steps", type=int, default=200)
    ap.add_argument("--reps", type=int, default=2)
    ap.add_argument("--chunk", type=int, default=4)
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
               str(a.steps), "--reps", str(a.reps), "--chunk", str(a.chunk)]
        r = subprocess.run(cmd, capture_output=True, text=True, env=env, check=False)
        line = [ln for ln in r.stdout.splitlines() if ln.startswith("RESULT ")]
        if r.returncode or not line:
            print(r.stderr[-4000:], file=sys.stderr)
            raise SystemExit(f"worker with {d} devices failed")
        rows += json.loads(line[0][7:])
        for row in json.loads(line[0][7:]):
            print(row, flush=True)
    os.makedirs(os.path.dirname(a.out), exist_ok=True)
    cols = list(dict.fromkeys(k for r in rows for k in r))
    with open(a.out + ".csv", "w") as f:
        f.write(",".join(cols) + "\n")
        for r in rows:
            f.write(",".join(str(r.get(c, "")) for c in cols) + "\n")
    with open(a.out + ".md", "w") as f:
        f.write(f"{a.batch} Taylor-Green runs of {rows[0]['n_particles']} particles (K = {rows[0]['K']}), "
                f"{a.steps} steps, float32, viscosity varied; 2-core CPU shared with other jobs (load average "
                f"{rows[-1]['load']}); best of {a.reps}; command: `python experiments/bench_batch.py`.\n\n")
        f.write("| host devices | variant | seconds for all members | speed-up vs sequential | M particle-steps/s | "
                "first call [s] | max abs dv vs sequential, step 20 | final |\n|---|---|---|---|---|---|---|---|\n")
        for r in rows:
            f.write(f"| {r['devices']} | {r['variant']} | {r['seconds']} | {r['speedup_vs_sequential']} | "
                    f"{r['M_particle_steps_per_s']} | {r['first_call_s']} | {r.get('max_dv_step20', '-')} | "
                    f"{r.get('max_dv_final', '-')} |\n")
    print("wrote", a.out + ".csv", a.out + ".md")


if __name__ == "__main__":
    main()
