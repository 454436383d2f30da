"""A short, prepared benchmark for one accelerator (issue 13 item 6): run it through ``bench_gpu.sh``.

    bash experiments/bench_gpu.sh                      # GPU: ~1M-particle TGV 2D and dam break 3D, gradients
    bash experiments/bench_gpu.sh --quick --out /tmp/s # CPU smoke test: tiny sizes, ~100 s on one core
    python experiments/bench_gpu.py --skip grad --scale 0.25 --budget-db3d 120

Measures (each skippable with ``--skip``, each in its own process under a wall-time budget plus what
the measures before it left unused, all under ``--total-budget`` seconds; a measure cut off by its
budget keeps what it had measured):
  tgv   Taylor-Green 2D (``taylor_green``, its default scheme), ~``scale`` x 1M particles;
  db3d  dam break 3D (``dam_break_3d``), ~``scale`` x 1M particles (fluid + walls);
        both with the scene's fixed dt: particle-steps/s over ``--reps`` chunks of ``--steps`` steps
        (median) after one warm-up chunk; compile time (XLA, the chunk) and set-up time (scene build,
        neighbour allocation, initial state) reported separately;
  grad  gradient of a ``--grad-steps`` rollout of TGV at each ``--grad-n`` size w.r.t. all of Params
        (the loss of ``bench_gradients.py``: final fluid kinetic energy): gradient / forward wall time
        (best of ``--reps``) and both compile times; ``--grad-checkpoint auto``: no checkpointing where
        the predicted plan fits half the device memory (2,500 particles on an H100), else
        ``checkpoint_every=10`` (40k), and 10 as well where XLA's actual plan exceeds 0.9 of the device.
Before building anything each measure prints its memory estimate (``jsph.memory``: the [N, K] neighbour
list and the pair quantities) against the device's memory, then the list as allocated and XLA's plan.
Timing: wall time (``time.perf_counter``) around ``jax.block_until_ready``. No GPU is assumed: on CPU
the table says backend cpu. Writes OUT/gpu_bench.md and OUT/gpu_bench.csv after every measure
(``--out``; default $OUT if set, else docs/tables).
"""

from __future__ import annotations

import _timing_env  # noqa: F401,I001  (first: no persistent compilation cache in timed runs)

import argparse
import csv
import json
import math
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
MEASURES = ("tgv", "db3d", "grad")
# dam_break_3d: particles ~ FLUID_M3 / dx^3 (the column's lattice) + WALL_M2 / dx^2 (3 wall layers of the tank
# and obstacle); fitted to the scene built at dx = 0.06, 0.04, 0.03 (13,050 / 31,228 / 60,082 particles)
FLUID_M3, WALL_M2, DB3D_MAX_DX = 0.63, 35.0, 0.1
# XLA's plan of the un-checkpointed TGV gradient (float32, K = 30), bytes per particle-step (measured on CPU:
# 102 MiB for 400 particles x 20 steps); ``--grad-checkpoint auto`` checkpoints where it exceeds half
# the device memory
PLAIN_GRAD_BYTES = 14e3


def tgv_dx(n: float) -> float:
    return 1.0 / max(10, round(math.sqrt(n)))


def db3d_dx(n: float) -> float:
    """The dx whose dam_break_3d has about n particles (bisection on the fitted count)."""
    lo, hi = 1e-4, DB3D_MAX_DX
    for _ in range(60):
        mid = math.sqrt(lo * hi)
        lo, hi = (mid, hi) if FLUID_M3 / mid**3 + WALL_M2 / mid**2 > n else (lo, mid)
    return float(f"{hi:.3g}")


# ---- worker: one measure in this process ---------------------------------------------------------------

class Recorder:
    """The measure's result, rewritten to ``path`` after every stage (a killed worker leaves what it had)."""

    def __init__(self, path: str, **fields):
        self.path, self.row = path, dict(fields)

    def __call__(self, **fields):
        self.row.update(fields)
        with open(self.path + ".tmp", "w") as f:
            json.dump(self.row, f)
        os.replace(self.path + ".tmp", self.path)


def device_facts():
    """(facts for the report, the device memory limit in bytes)."""
    import jax
    import jaxlib

    from jsph.memory import available_bytes

    d = jax.devices()[0]
    stats = d.memory_stats() or {}
    limit = stats.get("bytes_limit") or available_bytes()[0]
    facts = dict(backend=jax.default_backend(), device=f"{d.device_kind} ({d})", n_devices=jax.device_count(),
                 jax=jax.__version__, jaxlib=jaxlib.__version__, device_limit_GiB=round(limit / 2**30, 1))
    return facts, limit


def peak_mib():
    import jax

    stats = jax.devices()[0].memory_stats() or {}
    return round(stats["peak_bytes_in_use"] / 2**20) if "peak_bytes_in_use" in stats else None


def say(*a):
    print("  [bench_gpu]", *a, flush=True)


def plan_bytes(compiled) -> int:
    """XLA's buffer assignment of a compiled program: temporaries + arguments + outputs (0 if unknown)."""
    m = compiled.memory_analysis()
    return (m.temp_size_in_bytes + m.argument_size_in_bytes + m.output_size_in_bytes) if m else 0


def memory_note(n: int, dim: int, k: int, itemsize: int, limit: int, what: str) -> tuple[float, bool]:
    """Print the forward-run estimate of jsph.memory for n particles and a list k wide; (GiB, fits)."""
    from jsph.memory import run_bytes

    est = run_bytes(n, dim, k, itemsize)
    est.pop("host geometry (float64 lattice)")  # host RAM, not device memory
    need = sum(est.values())
    say(f"memory {what}: N = {n:,}, K = {k}: neighbour list [N, K] int32 {n * k * 4 / 2**20:,.0f} MiB, "
        f"list + pair quantities {est['neighbour list and pair quantities'] / 2**30:.2f} GiB, "
        f"total {need / 2**30:.2f} GiB of {limit / 2**30:.1f} GiB")
    return round(need / 2**30, 2), need < limit


def forward(spec: dict, rec: Recorder):
    import warnings

    import equinox as eqx
    import jax
    import numpy as np

    import jsph
    from jsph.driver.chunk import init_run, lower_chunk
    from jsph.memory import neighbor_capacity

    warnings.filterwarnings("ignore", message=r"dx: .* no whole number of rows")  # LatticeRemainderWarning
    facts, limit = device_facts()
    rec(**facts)
    name, dx, dim = spec["scene"], spec["dx"], 2 if spec["scene"] == "taylor_green" else 3
    itemsize = 8 if spec["dtype"] == "float64" else 4
    est_gib, fits = memory_note(spec["n_target"], dim, neighbor_capacity(dim), itemsize, limit,
                                "estimate (jsph.memory, before the build)")
    rec(est_GiB=est_gib)
    if not fits and not spec["force"]:
        return rec(status="skipped: the estimate exceeds the device memory (--force to try)")
    rec(status="building the scene")
    t0 = time.perf_counter()
    import dataclasses

    sc = dataclasses.replace(jsph.make_scene(name, dx=dx, dtype=spec["dtype"], nnps=spec["nnps"], time_step="fixed"),
                             neighbor_tiers=2)  # 1M particles: a long run's list
    rec(build_s=round(time.perf_counter() - t0, 2), n=sc.n_particles, n_fluid=sc.scheme.n_fluid)
    rec(status="allocating the neighbour list")
    t0 = time.perf_counter()
    st, n_realloc = init_run(sc)
    jax.block_until_ready(st)
    k = int(st.nbrs.idx.shape[1])
    rec(setup_s=round(time.perf_counter() - t0, 2), K=k, list_MiB=round(sc.n_particles * k * 4 / 2**20),
        reallocations=n_realloc)
    memory_note(sc.n_particles, dim, k, itemsize, limit, "as allocated")
    args = lambda s: (sc.scheme, sc.search, sc.stepper, tuple(sc.motions), s, sc.params, spec["steps"], None)

    def compiled_for(s):
        t0 = time.perf_counter()
        c = lower_chunk(*args(s)).compile()
        return c, time.perf_counter() - t0, plan_bytes(c.compiled)

    rec(status="compiling")
    chunk, compile_s, xla = compiled_for(st)
    say(f"XLA plans {xla / 2**20:,.0f} MiB for a chunk of {spec['steps']} steps (compile {compile_s:.1f} s)")
    rec(compile_s=round(compile_s, 2), xla_MiB=round(xla / 2**20))
    if xla > limit:
        return rec(status=f"skipped: XLA plans {xla / 2**30:.1f} GiB")

    def one_chunk(s):
        """A timed chunk; on neighbour overflow the list grows (as the driver does), recompiled, rerun."""
        nonlocal chunk, compile_s, n_realloc
        while True:
            t0 = time.perf_counter()
            new, info = chunk(*args(s))
            jax.block_until_ready(new)
            wall = time.perf_counter() - t0
            if not int(new.nbrs.overflow):
                return new, info, wall
            s = eqx.tree_at(lambda q: q.nbrs, s, sc.search.reallocate(s.particles.position, s.particles.h,
                                                                      new.nbrs))
            chunk, c_s, _ = compiled_for(s)
            compile_s += c_s
            n_realloc += 1
            rec(compile_s=round(compile_s, 2), reallocations=n_realloc)

    rec(status="warm-up")
    st, info, warm = one_chunk(st)
    rec(warmup_s=round(warm, 3), status="partial: warm-up only")
    walls, rebuilt = [], []
    while len(walls) < spec["reps"] and time.time() + 1.5 * (walls or [warm])[-1] < spec["deadline"]:
        st, info, wall = one_chunk(st)
        walls.append(wall)
        rebuilt.append(int(np.sum(np.asarray(info.rebuilt))))
        w = statistics.median(walls)
        rec(reps=len(walls), chunk_s=round(w, 4), steps_per_s=round(spec["steps"] / w, 2),
            Mparticle_steps_per_s=round(sc.n_particles * spec["steps"] / w / 1e6, 3),
            rebuilds_per_step=round(statistics.median(rebuilt) / spec["steps"], 3),
            peak_device_MiB=peak_mib())
    bad = int(np.bitwise_or.reduce(np.asarray(info.bad)))
    status = "ok" if len(walls) == spec["reps"] else f"partial: {len(walls)} of {spec['reps']} reps in budget"
    rec(status=status if not bad else f"{status}; blow-up flag {bad}")


def gradient(spec: dict, rec: Recorder):
    import jax
    import numpy as np

    import jsph
    from jsph.memory import grad_bytes, neighbor_capacity

    facts, limit = device_facts()
    rec(**facts)
    n, steps = spec["n_target"], spec["steps"]
    est = grad_bytes(n, 2, neighbor_capacity(2), steps)
    est_gib = round(est["checkpointed residuals"] / 2**30, 2)
    say(f"memory estimate (jsph.memory.grad_bytes, K = {neighbor_capacity(2)}): gradient through {steps} "
        f"steps of {n:,} particles: residuals {est_gib:.2f} GiB, total {sum(est.values()) / 2**30:.2f} GiB "
        f"of {limit / 2**30:.1f} GiB; XLA's plan below is what is checked")
    rec(est_residuals_GiB=est_gib)
    scene = jsph.make_scene("taylor_green", dx=spec["dx"], dtype=spec["dtype"], nnps=spec["nnps"])
    rec(n=scene.n_particles)

    def compile_loss(ck, grad):
        """The gradient, or the forward loss with the rollout's error flags (overflow | blow-up)."""
        fn = jsph.make_rollout(scene, steps, checkpoint_every=ck)
        loss = lambda p: fn(p).info.kinetic_energy[-1]
        flagged = lambda p: (lambda out: (out.info.kinetic_energy[-1], out.overflow | out.bad))(fn(p))
        t0 = time.perf_counter()
        c = jax.jit(jax.grad(loss) if grad else flagged).lower(scene.params).compile()
        return c, round(time.perf_counter() - t0, 2), plan_bytes(c), int(fn.nbrs.idx.shape[1])

    rec(status="compiling")
    fwd, c_fwd, _, k = compile_loss(None, False)
    rec(K=k, compile_fwd_s=c_fwd)
    ck = spec["checkpoint"]
    if ck == "auto":
        itemsize = 8 if spec["dtype"] == "float64" else 4
        plain = PLAIN_GRAD_BYTES * scene.n_particles * steps * k / 30 * itemsize / 4
        ck = "0" if plain < 0.5 * limit or steps % 10 else "10"
        say(f"plain gradient predicted at {plain / 2**30:.1f} GiB: checkpoint_every = {ck}")
    grd, c_grd, xla, _ = compile_loss(int(ck) or None, True)
    if xla > 0.9 * limit and ck == "0" and steps % 10 == 0:
        say(f"plain gradient plans {xla / 2**30:.1f} GiB > 0.9 x the device's: checkpoint_every = 10 instead")
        ck, (grd, c_grd2, xla, _) = "10", compile_loss(10, True)
        c_grd += c_grd2
    config = "plain" if ck == "0" else f"ckpt {ck}"
    say(f"XLA plans {xla / 2**20:,.0f} MiB for the {config} gradient (compile {c_grd:.1f} s)")
    rec(config=config, compile_grad_s=c_grd, xla_grad_MiB=round(xla / 2**20))
    if xla > 0.9 * limit:
        return rec(status=f"skipped: the gradient plans {xla / 2**30:.1f} GiB")
    rec(status="warm-up")
    flags = int(fwd(scene.params)[1])
    g = grd(scene.params)
    finite = all(bool(np.all(np.isfinite(np.asarray(v)))) for v in jax.tree_util.tree_leaves(g))
    rec(status="partial: warm-up only", grad_finite=finite)
    best = {"forward_s": math.inf, "grad_s": math.inf}
    for rep in range(spec["reps"]):
        for key, f in (("forward_s", fwd), ("grad_s", grd)):
            t0 = time.perf_counter()
            jax.block_until_ready(f(scene.params))
            best[key] = min(best[key], time.perf_counter() - t0)
        rec(reps=rep + 1, forward_s=round(best["forward_s"], 4), grad_s=round(best["grad_s"], 4),
            grad_over_forward=round(best["grad_s"] / best["forward_s"], 2), peak_device_MiB=peak_mib())
        if time.time() + 1.5 * (best["forward_s"] + best["grad_s"]) > spec["deadline"]:
            break
    flagged = f"; rollout flags {flags}" if flags else ""
    rec(status=("ok" if finite else "ok; NON-FINITE gradient") + flagged)


def worker(spec_json: str):
    spec = json.loads(spec_json)
    rec = Recorder(spec["result"], measure=spec["measure"], case=spec["case"], dtype=spec["dtype"],
                   steps=spec["steps"], dx=round(spec["dx"], 6), status="started")
    try:
        (gradient if spec["measure"] == "grad" else forward)(spec, rec)
    except Exception as e:  # one line in the table, the traceback on stderr
        rec(status=f"error: {type(e).__name__}: {str(e).splitlines()[0][:200] if str(e) else ''}")
        raise


# ---- parent: plan, budgets, tables ----------------------------------------------------------------------

def plan(a) -> list[dict]:
    common = dict(dtype=a.dtype, nnps=a.nnps, reps=a.reps, force=a.force, checkpoint=a.grad_checkpoint)
    n = a.scale * 1e6
    out = []
    if "tgv" not in a.skip:
        dx = tgv_dx(n)
        out.append(dict(common, measure="tgv", case="taylor_green 2D", scene="taylor_green", dx=dx,
                        n_target=round(1 / dx) ** 2, steps=a.steps, budget=a.budget_tgv))
    if "db3d" not in a.skip:
        dx = db3d_dx(n)
        out.append(dict(common, measure="db3d", case="dam_break_3d", scene="dam_break_3d", dx=dx,
                        steps=a.steps, n_target=round(FLUID_M3 / dx**3 + WALL_M2 / dx**2),
                        budget=a.budget_db3d))
    if "grad" not in a.skip:
        for ng in a.grad_n:
            dx = tgv_dx(ng)
            out.append(dict(common, measure="grad", case="taylor_green 2D", dx=dx, steps=a.grad_steps,
                            n_target=round(1 / dx) ** 2, budget=a.budget_grad))
    return out


def cell(r: dict, key: str, spec: str = "") -> str:
    v = r.get(key)
    return "-" if v is None or v == "" else (format(v, spec) if spec else str(v))


#: markdown columns: (header, key of the row or a function of the row)
FORWARD_COLUMNS = [
    ("case", "case"), ("N (fluid)", lambda r: f"{cell(r, 'n', ',')} ({cell(r, 'n_fluid', ',')})"),
    ("dtype", "dtype"), ("K", "K"), ("list [N,K] MiB", "list_MiB"), ("est. GiB", "est_GiB"),
    ("XLA MiB", "xla_MiB"), ("peak MiB", "peak_device_MiB"), ("build s", "build_s"), ("set-up s", "setup_s"),
    ("compile s", "compile_s"),
    ("steps x reps", lambda r: f"{r['steps']} x {cell(r, 'reps')}"), ("s / chunk", "chunk_s"),
    ("steps/s", "steps_per_s"), ("M particle-steps/s", "Mparticle_steps_per_s"),
    ("rebuilds/step", "rebuilds_per_step"), ("status", "status")]
GRAD_COLUMNS = [
    ("case", "case"), ("N", lambda r: cell(r, "n", ",")), ("steps", "steps"), ("K", "K"),
    ("config", "config"), ("forward s", "forward_s"), ("gradient s", "grad_s"),
    ("gradient / forward", "grad_over_forward"), ("compile fwd s", "compile_fwd_s"),
    ("compile grad s", "compile_grad_s"), ("XLA grad MiB", "xla_grad_MiB"), ("peak MiB", "peak_device_MiB"),
    ("finite", "grad_finite"), ("status", "status")]


def markdown(rows: list[dict], columns) -> list[str]:
    out = ["| " + " | ".join(h for h, _ in columns) + " |", "|" + "---|" * len(columns)]
    text = lambda r, c: c(r) if callable(c) else cell(r, c)
    return out + ["| " + " | ".join(text(r, c) for _, c in columns) + " |" for r in rows]


def write_tables(rows: list[dict], out: str, argv: list[str], t_total: float) -> str:
    """OUT/gpu_bench.csv (every field of every row) and OUT/gpu_bench.md; returns the markdown."""
    os.makedirs(out, exist_ok=True)
    keys = list(dict.fromkeys(k for r in rows for k in r))
    with open(os.path.join(out, "gpu_bench.csv"), "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=keys)
        w.writeheader()
        w.writerows(rows)
    fx = next((r for r in rows if r.get("backend")), {})
    lines = [f"<!-- written by `bash experiments/bench_gpu.sh {' '.join(argv)}`; do not edit by hand -->",
             "### GPU benchmark (`experiments/bench_gpu.sh`)", "",
             f"Backend **{fx.get('backend', '?')}**: {fx.get('device', '?')}, {fx.get('n_devices', '?')} "
             f"device(s), memory limit {fx.get('device_limit_GiB', '?')} GiB; jax {fx.get('jax', '?')}, "
             f"jaxlib {fx.get('jaxlib', '?')}; host {os.cpu_count()} CPUs; {time.strftime('%Y-%m-%d %H:%M')} "
             f"UTC; {t_total:.0f} s in all. Wall time around `jax.block_until_ready`, each measure in its "
             "own process.", "",
             "Forward: the scene's scheme at its fixed dt; median chunk after one warm-up chunk; set-up = "
             "neighbour allocation + initial state (their compiles included); compile = XLA, the chunk.", ""]
    lines += markdown([r for r in rows if r["measure"] != "grad"], FORWARD_COLUMNS)
    lines += ["", "Gradient of a rollout w.r.t. all of Params (loss: the final fluid kinetic energy; "
              "adaptive dt), best of the reps.", ""]
    lines += markdown([r for r in rows if r["measure"] == "grad"], GRAD_COLUMNS)
    with open(os.path.join(out, "gpu_bench.md"), "w") as f:
        f.write("\n".join(lines) + "\n")
    return "\n".join(lines)


def main(argv=None):
    argv = sys.argv[1:] if argv is None else argv
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--worker", help=argparse.SUPPRESS)
    ap.add_argument("--quick", action="store_true", help="smoke-test sizes (CPU): scale 0.002, grad-n 400, "
                    "grad-steps 20, steps 10, reps 2")
    ap.add_argument("--scale", type=float, help="forward sizes in millions of particles (default 1)")
    ap.add_argument("--steps", type=int, help="steps per timed chunk (default 50)")
    ap.add_argument("--reps", type=int, help="timed chunks / gradient repetitions (default 3)")
    ap.add_argument("--grad-n", type=int, nargs="+", help="TGV sizes of the gradient (default 2500 40000)")
    ap.add_argument("--grad-steps", type=int, help="rollout length of the gradient (default 100)")
    ap.add_argument("--grad-checkpoint", default="auto", help="checkpoint_every of the gradient: 0 (plain), "
                    "k, or auto (plain where its predicted XLA plan fits half the device memory, else 10)")
    ap.add_argument("--dtype", default="float32", choices=["float32", "float64"])
    ap.add_argument("--nnps", default="improved_linked_list")
    ap.add_argument("--skip", nargs="*", default=[], choices=MEASURES)
    ap.add_argument("--budget-tgv", type=float, default=110.0, help="seconds (default 110)")
    ap.add_argument("--budget-db3d", type=float, default=140.0, help="seconds (default 140)")
    ap.add_argument("--budget-grad", type=float, default=115.0, help="seconds per size (default 115)")
    ap.add_argument("--total-budget", type=float, default=480.0, help="seconds for everything (default 480)")
    ap.add_argument("--force", action="store_true", help="run past a forward estimate > the memory")
    ap.add_argument("--out", default=os.environ.get("OUT") or os.path.join(ROOT, "docs", "tables"))
    a = ap.parse_args(argv)
    if a.worker:
        return worker(a.worker)
    quick = dict(scale=0.002, steps=10, reps=2, grad_n=[400], grad_steps=20)
    full = dict(scale=1.0, steps=50, reps=3, grad_n=[2500, 40000], grad_steps=100)
    for k, v in (quick if a.quick else full).items():
        if getattr(a, k) is None:
            setattr(a, k, v)
    t_start = time.time()
    tmp = tempfile.mkdtemp(prefix="bench_gpu_")
    rows, failed, saved = [], False, 0.0
    for i, spec in enumerate(plan(a)):
        left = a.total_budget - (time.time() - t_start)
        budget = min(spec["budget"] + saved, left)  # what earlier measures left unused passes on
        spec.update(result=os.path.join(tmp, f"{i}.json"), deadline=time.time() + budget - 10.0)
        print(f"[bench_gpu] {spec['measure']}: {spec['case']}, dx = {spec['dx']:.5g} (~{spec['n_target']:,} "
              f"particles), budget {budget:.0f} s", flush=True)
        if left < 20:
            rows.append(dict(measure=spec["measure"], case=spec["case"], dtype=a.dtype, steps=spec["steps"],
                             dx=spec["dx"], status="skipped: total budget spent"))
            continue
        t0 = time.time()
        try:
            rc = subprocess.run([sys.executable, __file__, "--worker", json.dumps(spec)], timeout=budget)
            note = "" if rc.returncode == 0 else f" (exit {rc.returncode})"
        except subprocess.TimeoutExpired:
            note = f" (cut off at the {budget:.0f} s budget)"
        try:
            with open(spec["result"]) as f:
                row = json.load(f)
        except (OSError, ValueError):
            row = dict(measure=spec["measure"], case=spec["case"], dtype=a.dtype, steps=spec["steps"],
                       dx=spec["dx"], status="no result")
        row["status"] += note
        row["wall_s"] = round(time.time() - t0, 1)
        saved = max(0.0, budget - row["wall_s"])
        failed |= row["status"].startswith(("error", "no result"))
        rows.append(row)
        print(f"[bench_gpu] {spec['measure']} done in {row['wall_s']} s: {row['status']}", flush=True)
        write_tables(rows, a.out, argv, time.time() - t_start)
    shutil.rmtree(tmp, ignore_errors=True)
    print(write_tables(rows, a.out, argv, time.time() - t_start))
    print(f"[bench_gpu] wrote {os.path.join(a.out, 'gpu_bench.md')} and gpu_bench.csv "
          f"({time.time() - t_start:.0f} s)")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
