"""Solver throughput: jsph vs JAX-SPH and PySPH, side by side in one run (a benchmark, not a test).

    python experiments/bench_solver.py                  # full table (~15-25 min on 2 cores)
    python experiments/bench_solver.py --quick          # TGV 10k float32 only
    python experiments/bench_solver.py --no-peers       # jsph only

Cases: Taylor-Green 2D at 2.5k / 10k / 40k particles and the 2D dam break (~5k fluid + walls),
float32 and float64. jsph: particle-steps/s over a jitted chunk of STEPS steps after one
compiled warm-up chunk, median of 3, each measurement in its own process, pinned to one core
(`taskset -c 1`) and also unpinned (both cores). Peers (same machine, same run, pinned to one
core): `../shared/peers/jaxsph.sh` (jax-sph 0.1.0 on jax 0.4.29; `--mode loop` is its own time
loop, `--mode scan` a lax.scan) and `../shared/peers/pysph_solver.sh` (PySPH 1.0b2 TVF
Taylor-Green, one thread). Also a profile of one jsph step: neighbour build (amortised over the
measured rebuild rate) vs pair terms (one RHS evaluation) vs the rest (integration).
Writes docs/tables/bench_solver.md (shown by docs/benchmarks.md).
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
PEERS = os.path.join(ROOT, "..", "shared", "peers")
OUT = os.path.join(ROOT, "docs", "tables", "bench_solver.md")
CORE = os.environ.get("JSPH_BENCH_CORE", "1")  # the core that single-thread rows are pinned to


def worker(case: str, dx: float, steps: int, dtype: str, profile: bool):
    """Measure jsph in this process; print one JSON line."""
    import jax
    import jax.numpy as jnp
    import equinox as eqx

    import jsph
    from jsph.driver.chunk import init_run
    from jsph.driver.chunk import run_chunk as _driver_chunk

    if dtype == "float64":
        jax.config.update("jax_enable_x64", True)  # before any scene is built (make_scene insists)
    scene_name = {"tgv": "taylor_green", "db": "dam_break"}[case]
    opts = {"dx": dx, "dtype": dtype}
    if case == "tgv":  # the benchmark's fixed workload: the TGV scheme of the earlier tables and of the peers'
        # comparison (background pressure, plain shift, no delta-SPH), not the scene's newer default
        # (consistent shift + delta-SPH, difference-form pressure, corrected viscosity: docs/validation.md; its
        # cost is measured in docs/benchmarks.md)
        from jsph.scenes.taylor_green import FORMER_SCHEME

        opts.update(FORMER_SCHEME)
    if case == "db":  # the dam break of the earlier tables (delta-SPH + artificial viscosity), not the Riemann default
        opts["scheme"] = "standard"
    sc = jsph.make_scene(scene_name, time_step="fixed", **opts)  # the same steps as the peers' fixed dt
    import dataclasses  # the per-step rate of a long run: two neighbour tiers (what "auto" takes from 5e7 steps)

    sc = dataclasses.replace(sc, neighbor_tiers=2)
    st, _ = init_run(sc)
    no_stop = jnp.asarray(jnp.inf, st.time.dtype)

    def run_chunk(scheme, search, dt, state, params, n):
        return _driver_chunk(scheme, search, sc.stepper, (), state, params, n, no_stop)
    cpu_times = []

    def checked(st):
        """One timed chunk; on neighbour overflow grow capacities (as the driver does), recompile, retime."""
        while True:
            t0, c0 = time.perf_counter(), time.process_time()
            new, info = run_chunk(sc.scheme, sc.search, sc.dt, st, sc.params, steps)
            jax.block_until_ready(new)
            dt_ = time.perf_counter() - t0
            cpu_times.append(time.process_time() - c0)
            if not int(new.nbrs.overflow):
                return new, info, dt_, False
            nb = sc.search.reallocate(st.particles.position, st.particles.h,
                                      eqx.tree_at(lambda s: s.overflow, st.nbrs, new.nbrs.overflow))
            st = eqx.tree_at(lambda s: s.nbrs, st, nb)
            jax.block_until_ready(run_chunk(sc.scheme, sc.search, sc.dt, st, sc.params, steps))  # compile

    t0 = time.perf_counter()
    st, info, _, _ = checked(st)
    compile_s = time.perf_counter() - t0
    times, rebuilds = [], []
    cpu_times.clear()
    for _ in range(3):
        st, info, dt_, _ = checked(st)
        times.append(dt_)
        rebuilds.append(int(info.rebuilt.sum()))
    wall = statistics.median(times)
    n = sc.n_particles
    k_mean = float(jnp.mean(st.nbrs.counts()))
    res = dict(code="jsph", case=case, n=n, n_fluid=sc.scheme.n_fluid, steps=steps, dtype=dtype, wall_s=wall,
               steps_per_s=steps / wall, particle_steps_per_s=n * steps / wall, compile_s=compile_s,
               rebuild_rate=statistics.median(rebuilds) / steps, neighbours_per_particle=k_mean,
               pair_interactions_per_s=sc.scheme.n_fluid * k_mean * steps / wall, jax=jax.__version__,
               max_neighbors=int(st.nbrs.max_neighbors), tiers=list(st.nbrs.tiers),
               slots_per_particle=st.nbrs.slots / n, cpu_s=statistics.median(cpu_times),
               umax_ratio=None)
    if profile:  # in-loop ablation: standalone calls of one RHS are dominated by buffer allocation
        res.update(in_loop_profile(sc, st, steps, run_chunk))
    print("JSON " + json.dumps(res))


def in_loop_profile(sc, st, steps, run_chunk):
    """Per step (CPU s), measured inside the scan: the full step, the step whose neighbour list is never
    rebuilt (build = the difference), and the step whose scheme has no pair stage (the rest: EOS, dt,
    integration, the loop; pair terms = no-rebuild - rest). Same chunk length, three alternating rounds,
    medians."""
    import equinox as eqx
    import jax

    class NoRebuild(eqx.Module):
        search: eqx.Module

        def update(self, position, h, nbrs):
            # the barrier keeps the list a loop-carried value: without it XLA hoists the index work of
            # the loop-invariant list out of the scan and the difference overstates the build
            return jax.lax.optimization_barrier(nbrs)

        def __getattr__(self, name):
            if name == "search":
                raise AttributeError(name)
            return getattr(self.search, name)

    from jsph.scheme.stages import BodyLoads

    # no pair stage; a scheme with bodies keeps an empty BodyLoads (the integrator insists on one)
    rest = tuple(BodyLoads(terms=()) for s in sc.scheme.stages if isinstance(s, BodyLoads))
    variants = {"full": (sc.scheme, sc.search), "frozen": (sc.scheme, NoRebuild(sc.search)),
                "rest": (eqx.tree_at(lambda s: s.stages, sc.scheme, rest), NoRebuild(sc.search))}
    states = {}
    for k, (scheme, search) in variants.items():  # compile each, then alternate (the host drifts)
        states[k], _ = run_chunk(scheme, search, sc.dt, st, sc.params, steps)
        jax.block_until_ready(states[k])
    ts = {k: [] for k in variants}
    for _ in range(3):
        for k, (scheme, search) in variants.items():
            c0 = time.process_time()
            states[k], _ = run_chunk(scheme, search, sc.dt, states[k], sc.params, steps)
            jax.block_until_ready(states[k])
            ts[k].append((time.process_time() - c0) / steps)
    full, frozen, rest = (statistics.median(ts[k]) for k in ("full", "frozen", "rest"))
    return dict(profile_step_s=full, profile_build_s=max(full - frozen, 0.0),
                profile_pairs_s=max(frozen - rest, 0.0), profile_rest_s=rest)


def run_jsph(case, dx, steps, dtype, pinned, profile=False):
    cmd = [sys.executable, __file__, "--worker", case, str(dx), str(steps), dtype] + (["--profile"] if profile else [])
    if pinned:
        cmd = ["taskset", "-c", CORE] + cmd
    env = dict(os.environ, JAX_PLATFORMS="cpu")
    out = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=1800)
    for line in out.stdout.splitlines():
        if line.startswith("JSON "):
            r = json.loads(line[5:])
            r["threads"] = "1 (taskset)" if pinned else "2 (unpinned)"
            return r
    raise RuntimeError(f"jsph worker failed: {out.stderr[-2000:]}")


def run_jaxsph(case, dx, steps, dtype, mode="loop"):
    cmd = ["taskset", "-c", CORE, "bash", os.path.join(PEERS, "jaxsph.sh"), case, str(dx), str(steps), dtype,
           "--mode", mode]
    out = subprocess.run(cmd, capture_output=True, text=True, timeout=3600)
    line = [ln for ln in out.stdout.splitlines() if ln.startswith("jaxsph ")]
    if not line:
        return None
    f = line[-1].split()
    return dict(code=f"JAX-SPH 0.1.0 ({mode})", case=case, n=int(f[2]), steps=int(f[3]), dtype=dtype,
                wall_s=float(f[4]), steps_per_s=float(f[5]), particle_steps_per_s=float(f[6]), jax="0.4.29",
                threads="1 (taskset)")


def run_pysph(nx, tf):
    cmd = ["taskset", "-c", CORE, "bash", os.path.join(PEERS, "pysph_solver.sh"), str(nx), str(tf)]
    out = subprocess.run(cmd, capture_output=True, text=True, timeout=3600)
    line = [ln for ln in out.stdout.splitlines() if ln.startswith("pysph ")]
    if not line:
        return None
    f = line[-1].split()
    return dict(code="PySPH 1.0b2 (TVF, Cython)", case="tgv", n=int(f[2]), steps=int(f[3]), dtype="float64",
                wall_s=float(f[4]), steps_per_s=int(f[3]) / float(f[4]), particle_steps_per_s=float(f[5]),
                jax="-", threads="1 (taskset)")


def table(rows):
    lines = ["| code | case | N | dtype | threads | jax | steps/s | M particle-steps/s | pair interactions/s "
             "| K or K1+K2 on M rows: slots per particle (mean neighbours) | M particle-steps per CPU-s |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        pis = f"{r['pair_interactions_per_s'] / 1e6:.1f} M" if r.get("pair_interactions_per_s") else "-"
        kk = "-"
        if r.get("max_neighbors"):
            t = r.get("tiers") or [r["max_neighbors"], 0, 0]
            kk = (f"{t[0]}+{t[2]} on {t[1]} rows: {r['slots_per_particle']:.1f} slots" if t[1] else str(t[0]))
            kk += f" ({r['neighbours_per_particle']:.1f})"
        cpu = f"{r['n'] * r['steps'] / r['cpu_s'] / 1e6:.3f}" if r.get("cpu_s") else "-"
        lines.append(f"| {r['code']} | {r['case']} | {r['n']} | {r['dtype']} | {r['threads']} | {r['jax']} | "
                     f"{r['steps_per_s']:.1f} | {r['particle_steps_per_s'] / 1e6:.3f} | {pis} | {kk} | {cpu} |")
    return "\n".join(lines)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--worker", nargs=4, metavar=("CASE", "DX", "STEPS", "DTYPE"))
    ap.add_argument("--profile", action="store_true")
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--no-peers", action="store_true")
    args = ap.parse_args()
    if args.worker:
        case, dx, steps, dtype = args.worker
        return worker(case, float(dx), int(steps), dtype, args.profile)

    # (case, jsph dx, peer dx, steps): TGV N = (1/dx)^2; dam break ~5k fluid (jsph: a/50; JAX-SPH: 0.02)
    cases = [("tgv", 0.01, 0.01, 100)] if args.quick else [
        ("tgv", 0.02, 0.02, 200), ("tgv", 0.01, 0.01, 100), ("tgv", 0.005, 0.005, 50), ("db", 0.05715 / 50, 0.02, 100)]
    dtypes = ["float32"] if args.quick else ["float32", "float64"]
    rows, ratios = [], []
    for case, dx, pdx, steps in cases:
        for dtype in dtypes:
            if case == "tgv" and dx == 0.005 and dtype == "float64":
                continue
            r1 = run_jsph(case, dx, steps, dtype, pinned=True, profile=(dtype == "float32"))
            r2 = run_jsph(case, dx, steps, dtype, pinned=False)
            rows += [r1, r2]
            print(table([r1, r2]).splitlines()[-2:], flush=True)
            if not args.no_peers:
                peer = run_jaxsph(case, pdx, steps, dtype)
                if peer:
                    rows.append(peer)
                    ratios.append((f"{case} N={r1['n']} {dtype}: jsph(1 core) / JAX-SPH loop(1 core)",
                                   r1["particle_steps_per_s"] / peer["particle_steps_per_s"]))
                if case == "tgv" and dx == 0.01 and dtype == "float32":
                    scan = run_jaxsph(case, pdx, steps, dtype, mode="scan")
                    if scan:
                        rows.append(scan)
                        ratios.append(("tgv 10k float32: jsph(1 core) / JAX-SPH scan(1 core)",
                                       r1["particle_steps_per_s"] / scan["particle_steps_per_s"]))
                if case == "tgv" and dtype == "float32" and dx in (0.01, 0.005):
                    nx = round(1 / dx)
                    ps = run_pysph(nx, 0.1 if nx == 100 else 0.03)  # 440 / 264 steps
                    if ps:
                        rows.append(ps)
                        ratios.append((f"tgv {nx * nx // 1000}k: jsph float32 (1 core) / PySPH (1 thread)",
                                       r1["particle_steps_per_s"] / ps["particle_steps_per_s"]))
    prof = [r for r in rows if r.get("profile_step_s")]
    text = ["# Solver throughput (generated by `python experiments/bench_solver.py`)", "",
            f"Machine: {os.cpu_count()} cores; measured {time.strftime('%Y-%m-%d %H:%M')} UTC; every row in this one run.",
            "jsph: Verlet-skin neighbour list (skin 0.25 h), improved linked list, cubic spline h = 1.23 dx; TGV with "
            "laminar viscosity and particle shifting; dam break with Adami walls, artificial viscosity and delta-SPH. "
            "Peers: their own cases (JAX-SPH: quintic h = dx, density summation for TGV; PySPH: TVF).", "",
            table(rows), "", "## Ratios", ""]
    text += [f"- {k}: **{v:.2f}x**" for k, v in ratios]
    if prof:
        text += ["", "## Where a jsph step spends its time (1 core, float32)", "",
                 "Measured inside the scan (CPU time per step, medians of 3 chunks): build = full step - the step "
                 "whose list is never rebuilt; rest = that step with no pair stage (EOS, dt, integration, loop); "
                 "pair terms = the difference (geometry, gathers, terms, sums).", "",
                 "| case | N | step [ms] | neighbour build amortised [ms] (rebuild rate) | pair terms [ms] | rest [ms] |",
                 "|---|---|---|---|---|---|"]
        for r in prof:
            text.append(f"| {r['case']} | {r['n']} | {1e3 * r['profile_step_s']:.2f} | {1e3 * r['profile_build_s']:.2f} "
                        f"({r['rebuild_rate']:.2f}) | {1e3 * r['profile_pairs_s']:.2f} | "
                        f"{1e3 * r['profile_rest_s']:.2f} |")
    os.makedirs(os.path.dirname(OUT), exist_ok=True)
    with open(OUT, "w") as f:
        f.write("\n".join(text) + "\n")
    print("\n".join(text))


if __name__ == "__main__":
    main()
