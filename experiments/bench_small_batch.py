"""Small-scene batches: the aggregate rate of ``run_batch`` over B members of ~400 particles against ONE
run with the same total number of particles (B x 400), for B = 1 ... 256 (a benchmark, not a test).

    python experiments/bench_small_batch.py                 # B = 1 4 16 64 256, 200 steps (~15 min)
    python experiments/bench_small_batch.py --batches 1 16 --steps 100

Workload: Taylor-Green (the scene's default scheme, float32), members of dx = 1/20 (400 particles)
differing in viscosity (Re 80-120); the reference single run is the same scene at dx = 1/(20 sqrt(B)),
i.e. B x 400 particles. Two settings, each in its own subprocess:

* one core: ``taskset -c $JSPH_BENCH_CORE`` (default 1), one host device, CPU time
  (``time.process_time``); variants ``run_batch`` with ``chunk="auto"`` (one member at a time on CPU,
  the default) and ``chunk=None`` (the whole batch in one vmap);
* both cores: unpinned, two host devices (``XLA_FLAGS=--xla_force_host_platform_device_count=2``),
  wall time; ``run_batch(mesh=True)`` (each device runs half of the members, one at a time) against
  the single run on the same process (one device; XLA may use the second core for its own threads).

Rates in M particle-steps/s, median of ``--reps`` interleaved repetitions after one warm-up call each;
ratio = batch rate / single-run rate. Writes docs/tables/batch_small.{csv,md}.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time

from validate_lib import write_rows

HERE = os.path.dirname(os.path.abspath(__file__))
OUT = os.path.join(os.path.dirname(HERE), "docs", "tables", "batch_small")
CORE = os.environ.get("JSPH_BENCH_CORE", "1")
DX_MEMBER = 1 / 20


def worker(batch: int, steps: int, reps: int, two_cores: bool) -> None:
    import jax
    import numpy as np

    import jsph

    clock = time.perf_counter if two_cores else time.process_time
    member = jsph.make_scene("taylor_green", dx=DX_MEMBER)
    single = jsph.make_scene("taylor_green", dx=DX_MEMBER / np.sqrt(batch))
    pb = jsph.sweep(member.params, viscosity=float(member.params.rho0[0]) / np.linspace(80.0, 120.0, batch))
    fn = jsph.make_rollout(single, steps)
    variants = {"single run": lambda: fn(single.params)}
    if two_cores:
        variants["run_batch mesh=True"] = lambda: jsph.run_batch(member, pb, steps, mesh=True, raise_on_error=False)
    else:
        variants["run_batch auto"] = lambda: jsph.run_batch(member, pb, steps, raise_on_error=False)
        variants["run_batch vmap"] = lambda: jsph.run_batch(member, pb, steps, chunk=None, raise_on_error=False)
    times = {k: [] for k in variants}
    for f in variants.values():
        jax.block_until_ready(f())
    for _ in range(reps):
        for k, f in variants.items():
            t0 = clock()
            jax.block_until_ready(f())
            times[k].append(clock() - t0)
    rows = []
    for k in variants:
        n = single.n_particles if k == "single run" else member.n_particles * batch
        t = statistics.median(times[k])
        rows.append(dict(setting="2 cores (wall)" if two_cores else "1 core (CPU time)", batch=batch,
                         member_particles=member.n_particles, variant=k, particles=n, steps=steps, seconds=t,
                         rate=n * steps / t / 1e6))
    print("RESULT " + json.dumps(rows), flush=True)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--batches", type=int, nargs="+", default=[1, 4, 16, 64, 256])
    ap.add_argument("--steps", type=int, default=200)
    ap.add_argument("--reps", type=int, default=3)
    ap.add_argument("--out", default=OUT)
    ap.add_argument("--worker", nargs=2, type=int, metavar=("BATCH", "TWO_CORES"))
    a = ap.parse_args()
    if a.worker:
        return worker(a.worker[0], a.steps, a.reps, bool(a.worker[1]))
    rows = []
    for b in a.batches:
        for two in (0, 1):
            env = dict(os.environ, JAX_PLATFORMS="cpu")
            cmd = [sys.executable, __file__, "--worker", str(b), str(two), "--steps", str(a.steps), "--reps",
                   str(a.reps)]
            if two:
                env["XLA_FLAGS"] = "--xla_force_host_platform_device_count=2"
            else:
                cmd = ["taskset", "-c", CORE] + cmd
            r = subprocess.run(cmd, capture_output=True, text=True, env=env, check=False)
            line = [ln for ln in r.stdout.splitlines() if ln.startswith("RESULT ")]
            if r.returncode or not line:
                print(r.stderr[-4000:], file=sys.stderr)
                raise SystemExit(f"worker B={b} two_cores={two} failed")
            new = json.loads(line[0][7:])
            ref = new[0]["rate"]
            for row in new:
                row["ratio"] = row["rate"] / ref
                print(f"{row['setting']:18s} B={b:4d} {row['variant']:20s} N={row['particles']:7d} "
                      f"{row['rate']:.3f} M p-steps/s  ratio {row['ratio']:.2f}", flush=True)
            rows += new
    write(rows, a)


def write(rows, a) -> None:
    m = rows[0]["member_particles"]
    intro = (f"Members of {m} particles (Taylor-Green, float32, {a.steps} steps) against one run of B x {m} "
             f"particles; median of {a.reps}; measured {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}; "
             f"command: `python experiments/bench_small_batch.py --batches {' '.join(map(str, a.batches))}`.")
    write_rows(a.out, rows, intro, [
        ("setting", "{setting}"), ("B", "{batch}"), ("variant", "{variant}"), ("particles", "{particles}"),
        ("M particle-steps/s", "{rate:.3f}"), ("ratio to the single run", "{ratio:.2f}")])


if __name__ == "__main__":
    main()
