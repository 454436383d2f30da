"""A/B throughput of the solver core: this checkout vs an earlier commit, side by side in one run.

    git worktree add /tmp/jsph_base 67cf4a4       # the pre-architecture commit (or any other)
    python experiments/bench_refactor.py --base /tmp/jsph_base [--rounds 3]

Each measurement runs in its own process pinned to one core (``taskset -c $JSPH_BENCH_CORE``, default 1),
A and B interleaved round by round; the figure is CPU time (``time.process_time``) per particle-step over a
jitted chunk of STEPS steps after a compiled warm-up chunk, the median over rounds. Cases: Taylor-Green 2D
10k float32 and the 2D dam break (~5k fluid + walls) float32; the new code runs the driver's chunk
(``t_stop`` given, as ``jsph run`` does) with the fixed step of the old code (the same work per step) and,
as a separate row, with its adaptive step. Writes docs/tables/bench_refactor.md.
"""

from __future__ import annotations

import _timing_env  # noqa: F401,I001  (first: no persistent compilation cache in timed runs)

import argparse
import json
import os
import statistics
import subprocess
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
OUT = os.path.join(ROOT, "docs", "tables", "bench_refactor.md")
CORE = os.environ.get("JSPH_BENCH_CORE", "1")
CASES = {"tgv10k": ("taylor_green", {"dx": 0.01}, 100), "db5k": ("dam_break", {"dx": 0.05715 / 50}, 100)}


def worker(case: str, mode: str):
    import jax
    import jax.numpy as jnp

    import jsph

    name, opts, steps = CASES[case]
    if mode == "old":
        from jsph.run.chunk import init_state, run_chunk

        sc = jsph.make_scene(name, **opts)
        nbrs = sc.search.allocate(sc.particles.position, sc.scheme.smoothing_length(sc.particles, sc.params))
        st = init_state(sc.scheme, sc.search, sc.dt, sc.particles, nbrs, sc.params)

        def chunk(s):
            return run_chunk(sc.scheme, sc.search, sc.dt, s, sc.params, steps)
    else:
        from jsph.driver.chunk import init_run, run_chunk

        sc = jsph.make_scene(name, time_step="fixed" if mode == "new_fixed" else "adaptive", **opts)
        st, _ = init_run(sc)

        def chunk(s):
            return run_chunk(sc.scheme, sc.search, sc.stepper, tuple(sc.motions), s, sc.params, steps,
                             jnp.asarray(jnp.inf, s.time.dtype))

    import equinox as eqx

    def checked(st):
        """One timed chunk; on neighbour overflow grow the list (as the driver does), recompile, retime."""
        while True:
            c0 = time.process_time()
            new, info = jax.block_until_ready(chunk(st))
            cpu = time.process_time() - c0
            if not int(new.nbrs.overflow):
                return new, info, cpu
            nb = sc.search.reallocate(st.particles.position, st.particles.h,
                                      eqx.tree_at(lambda s: s.overflow, st.nbrs, new.nbrs.overflow))
            st = eqx.tree_at(lambda s: s.nbrs, st, nb)
            jax.block_until_ready(chunk(st))  # compile outside the timing

    st, _, _ = checked(st)  # compile + warm-up
    cpu = []
    for _ in range(3):
        st, info, c = checked(st)
        cpu.append(c)
    n = sc.particles.n
    print(json.dumps({"case": case, "mode": mode, "n": n, "cpu_per_particle_step_us": 1e6 * min(cpu) / (n * steps),
                      "mean_dt": float(jnp.mean(info.dt)) if hasattr(info, "dt") else sc.dt}))


def run(case, mode, src):
    env = {**os.environ, "PYTHONPATH": src, "JAX_PLATFORMS": "cpu"}
    cmd = ["taskset", "-c", CORE, sys.executable, os.path.abspath(__file__), "--worker", case, mode]
    out = subprocess.run(cmd, env=env, capture_output=True, text=True, cwd="/tmp")
    if out.returncode:
        raise RuntimeError(out.stderr[-2000:])
    return json.loads(out.stdout.strip().splitlines()[-1])


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--base", help="checkout of the earlier commit (its jsph/ is imported for the A rows)")
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--worker", nargs=2)
    a = ap.parse_args()
    if a.worker:
        return worker(*a.worker)
    rows = {}
    for r in range(a.rounds):
        for case in CASES:
            for mode, src in (("old", a.base), ("new_fixed", ROOT), ("new_adaptive", ROOT)):
                res = run(case, mode, src)
                rows.setdefault((case, mode), []).append(res)
                print(r, res, flush=True)
    lines = ["# Solver core A/B: the architecture refactor vs its previous commit", "",
             f"`python experiments/bench_refactor.py --base <checkout of the previous commit>` "
             f"({time.strftime('%Y-%m-%d')}, one pinned core, CPU time, median of {a.rounds} interleaved rounds; "
             f"load {os.getloadavg()[0]:.1f})", "",
             "| case | N | old us/particle-step | new (fixed dt) | ratio new/old | new (adaptive dt) | mean dt adaptive / fixed |",
             "|---|---|---|---|---|---|---|"]
    for case in CASES:
        med = {m: statistics.median(x["cpu_per_particle_step_us"] for x in rows[(case, m)])
               for m in ("old", "new_fixed", "new_adaptive")}
        dts = {m: statistics.median(x["mean_dt"] for x in rows[(case, m)]) for m in ("new_fixed", "new_adaptive")}
        n = rows[(case, "old")][0]["n"]
        lines.append(f"| {case} | {n} | {med['old']:.3f} | {med['new_fixed']:.3f} | {med['new_fixed'] / med['old']:.3f} "
                     f"| {med['new_adaptive']:.3f} | {dts['new_adaptive'] / dts['new_fixed']:.3f} |")
    os.makedirs(os.path.dirname(OUT), exist_ok=True)
    with open(OUT, "w") as f:
        f.write("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
