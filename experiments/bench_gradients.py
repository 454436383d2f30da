"""Time and memory of the gradient of a rollout against the forward run, with and without checkpointing.

    python experiments/bench_gradients.py                       # TGV dx=1/20 (400 particles), 100/1000/5000 steps
    python experiments/bench_gradients.py --steps 100 --dx 0.0625

For each rollout length one worker process compiles every configuration, then times them
interleaved (best of ``--reps``), so that load from other jobs hits all configurations alike.
Per configuration it reports
  * time: wall seconds of one call (compiled, warm), and the ratio to the forward run;
  * xla_MB: XLA's buffer assignment for the compiled program (temporaries + arguments + outputs,
    ``Compiled.memory_analysis()``): the memory the run needs, independent of other processes;
  * rss_peak_MB / rss_delta_MB: the process's peak resident memory while the call runs (sampled every
    2 ms) and its rise above the resident memory just before the call.
Configurations whose planned XLA memory exceeds ``--max-run-gb`` are compiled (memory planned) but
not run. Loss: the fluid kinetic energy after the last step, differentiated w.r.t. all of Params.
Writes docs/tables/grad_memory_time.csv and .md (see docs/gradients.md).
"""

from __future__ import annotations

import _timing_env  # noqa: F401,I001  (first: no persistent compilation cache in timed runs)

import argparse
import json
import os
import subprocess
import sys
import threading
import time

CONFIGS = {  # name -> (checkpoint_every, remat_step) per rollout length; "auto" is make_rollout's default
    100: [("auto (default)", "auto", None), ("plain", None, False), ("ckpt 10", 10, False), ("ckpt 10 + remat", 10, True),
          ("nested 5x5 + remat", (5, 5), True)],
    1000: [("auto (default)", "auto", None), ("plain", None, False), ("ckpt 25", 25, False), ("ckpt 25 + remat", 25, True), ("nested 10x10", (10, 10), False),
           ("nested 10x10 + remat", (10, 10), True)],
    5000: [("auto (default)", "auto", None), ("plain", None, False), ("ckpt 50", 50, False), ("nested 10x10 + remat", (10, 10), True)],
}


def _rss_mb():
    """This process's resident memory [MiB] from /proc (Linux; no extra dependency)."""
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 2**20


class _Peak:
    def __init__(self):
        self.peak = _rss_mb()
        self._stop = threading.Event()
        self._t = threading.Thread(target=self._run, daemon=True)

    def _run(self):
        while not self._stop.is_set():
            self.peak = max(self.peak, _rss_mb())
            time.sleep(0.002)

    def __enter__(self):
        self._t.start()
        return self

    def __exit__(self, *a):
        self._stop.set()
        self._t.join()
        self.peak = max(self.peak, _rss_mb())


def worker(n: int, dx: float, dtype: str, reps: int, max_run_gb: float):
    import jax

    import jsph

    scene = jsph.make_scene("taylor_green", dx=dx, dtype=dtype)
    rows, runs = [], []
    for name, ck, remat in [("forward", None, False)] + CONFIGS[n]:
        fn = jsph.make_rollout(scene, n, checkpoint_every=ck, remat_step=remat)
        ck, remat = (fn.checkpoint or None) if ck == "auto" else ck, fn.remat_step  # as resolved

        def loss(params, fn=fn):
            out = fn(params)
            return out.info.kinetic_energy[-1]

        f = jax.jit(loss) if name == "forward" else jax.jit(jax.grad(loss))
        t0 = time.perf_counter()
        compiled = f.lower(scene.params).compile()
        m = compiled.memory_analysis()
        xla = (m.temp_size_in_bytes + m.argument_size_in_bytes + m.output_size_in_bytes) / 2**20
        row = {"n_steps": n, "config": name, "checkpoint_every": str(ck), "remat_step": remat,
               "compile_s": round(time.perf_counter() - t0, 1), "xla_MB": round(xla, 2)}
        rows.append(row)
        if xla / 1024 > max_run_gb:
            row["note"] = f"not run: needs {xla / 1024:.1f} GB"
            continue
        jax.block_until_ready(compiled(scene.params))  # warm
        runs.append((row, compiled))
    for _ in range(reps):
        for row, compiled in runs:
            before = _rss_mb()
            with _Peak() as pk:
                t0 = time.perf_counter()
                jax.block_until_ready(compiled(scene.params))
                dt = time.perf_counter() - t0
            row["time_s"] = min(row.get("time_s", float("inf")), round(dt, 4))
            row["rss_peak_MB"] = round(max(row.get("rss_peak_MB", 0.0), pk.peak), 1)
            row["rss_delta_MB"] = round(max(row.get("rss_delta_MB", 0.0), pk.peak - before), 1)
    fwd = rows[0]
    for r in rows:
        if "time_s" in r:
            r["time_vs_forward"] = round(r["time_s"] / fwd["time_s"], 2)
        r["xla_vs_forward"] = round(r["xla_MB"] / fwd["xla_MB"], 2)
        if "rss_peak_MB" in r:
            r["rss_peak_vs_forward"] = round(r["rss_peak_MB"] / fwd["rss_peak_MB"], 2)
    nb = jsph.make_rollout(scene, 1).nbrs
    meta = {"n_particles": scene.n_particles, "K": int(nb.max_neighbors), "tiers": list(nb.tiers),
            "dt": scene.dt, "dtype": dtype, "jax": jax.__version__, "load": os.getloadavg()}
    print("RESULT " + json.dumps({"rows": rows, "meta": meta}), flush=True)


def write_tables(results: list, meta: dict, out: str, dx: float, dtype: str):
    """``out``.csv (every field, csv-quoted: the segment tuples hold commas) and ``out``.md."""
    import csv

    os.makedirs(os.path.dirname(out) or ".", exist_ok=True)
    cols = ["n_steps", "config", "checkpoint_every", "remat_step", "time_s", "time_vs_forward", "xla_MB",
            "xla_vs_forward", "rss_peak_MB", "rss_peak_vs_forward", "rss_delta_MB", "compile_s", "note"]
    with open(out + ".csv", "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(cols)
        for r in results:
            w.writerow([r.get(c, "") for c in cols])
    fwd = {r["n_steps"]: r for r in results if r["config"] == "forward"}
    with open(out + ".md", "w") as f:
        f.write(f"TGV dx = {dx:.4g}: {meta['n_particles']} particles, K = {meta['K']} (K1, M, K2 = {tuple(meta.get('tiers', ()))}), {dtype}, jax {meta['jax']}, "
                f"2-core shared CPU (load average at the end {meta['load'][0]:.1f}).\n\n")
        f.write("| steps | configuration | time [s] | x forward | XLA buffers [MB] | x forward | peak RSS [MB] | "
                "x forward | RSS rise [MB] | compile [s] | x forward |\n|---|---|---|---|---|---|---|---|---|---|---|\n")
        for r in results:
            c_fwd = fwd[r["n_steps"]]["compile_s"]
            f.write(f"| {r['n_steps']} | {r['config']} | {r.get('time_s', '-')} | {r.get('time_vs_forward', '-')} | "
                    f"{r['xla_MB']} | {r['xla_vs_forward']} | {r.get('rss_peak_MB', r.get('note', '-'))} | "
                    f"{r.get('rss_peak_vs_forward', '-')} | {r.get('rss_delta_MB', '-')} | {r['compile_s']} | "
                    f"{r['compile_s'] / c_fwd:.1f} |\n")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--steps", type=int, nargs="+", default=[100, 1000, 5000])
    ap.add_argument("--dx", type=float, default=1 / 20)
    ap.add_argument("--dtype", default="float32")
    ap.add_argument("--reps", type=int, default=3)
    ap.add_argument("--max-run-gb", type=float, default=2.0)
    ap.add_argument("--out", default="docs/tables/grad_memory_time")
    ap.add_argument("--worker", type=int, default=None)
    a = ap.parse_args()
    if a.worker is not None:
        return worker(a.worker, a.dx, a.dtype, a.reps, a.max_run_gb)
    results, meta = [], None
    for n in a.steps:
        cmd = [sys.executable, __file__, "--worker", str(n), "--dx", str(a.dx), "--dtype", a.dtype,
               "--reps", str(a.reps if n < 5000 else max(1, a.reps - 1)), "--max-run-gb", str(a.max_run_gb)]
        t0 = time.perf_counter()
        r = subprocess.run(cmd, capture_output=True, text=True, check=False)
        line = [ln for ln in r.stdout.splitlines() if ln.startswith("RESULT ")]
        if r.returncode or not line:
            print(r.stderr[-4000:], file=sys.stderr)
            raise SystemExit(f"worker {n} failed")
        res = json.loads(line[0][7:])
        results += res["rows"]
        meta = res["meta"]
        print(f"n = {n}: {time.perf_counter() - t0:.0f} s", flush=True)
        for row in res["rows"]:
            print("  ", row, flush=True)
    write_tables(results, meta, a.out, a.dx, a.dtype)
    print("wrote", a.out + ".csv", a.out + ".md")


if __name__ == "__main__":
    main()
