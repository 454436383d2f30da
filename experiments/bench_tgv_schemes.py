"""Cost per step of the Taylor-Green schemes, side by side in one process (a benchmark, not a test).

    taskset -c 1 python experiments/bench_tgv_schemes.py          # TGV 10k float32, ~2 min

The former scheme (background pressure, plain shift, no delta-SPH: the workload of bench_solver.py and
of its peer comparison), the plain shift with delta-SPH and no background pressure, the consistent shift
(physics/ale.py; the default of sessions 8-15) and the scene's default since session 16 (the same with the
difference-form pressure gradient and the Laplacian-corrected viscosity, whose moment pass it adds).
Fixed dt, one compiled chunk of STEPS steps per variant (warm-up first), then ROUNDS rounds interleaved
across the variants; CPU time (process_time) of each chunk; median particle-steps/s and the ratio to the
former scheme.
Writes docs/tables/bench_tgv_schemes.md (shown by docs/benchmarks.md).
"""

from __future__ import annotations

import _timing_env  # noqa: F401,I001  (first: no persistent compilation cache in timed runs)

import os
import statistics
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
OUT = os.path.join(os.path.dirname(HERE), "docs", "tables", "bench_tgv_schemes.md")
from jsph.scenes.taylor_green import FORMER_SCHEME, PREVIOUS_DEFAULT  # noqa: E402  (options only)

VARIANTS = {
    "former (p_b = rho U^2, plain shift, no delta)": FORMER_SCHEME,
    "plain shift, p_b = 0, delta 0.1": dict(ale=False, **PREVIOUS_DEFAULT),
    "consistent shift, p_b = 0, delta 0.1 (default of sessions 8-15)": PREVIOUS_DEFAULT,
    "default: + difference-form pressure, corrected viscosity": {},
}
STEPS, ROUNDS, DX = 200, 5, 0.01


def main():
    import equinox as eqx
    import jax
    import jax.numpy as jnp

    import jsph
    from jsph.driver.chunk import init_run, run_chunk

    prepared = {}
    for name, options in VARIANTS.items():
        sc = jsph.make_scene("taylor_green", dx=DX, time_step="fixed", **options)
        st, _ = init_run(sc)
        stop = jnp.asarray(jnp.inf, st.time.dtype)

        def chunk(state, sc=sc, stop=stop):
            return run_chunk(sc.scheme, sc.search, sc.stepper, (), state, sc.params, STEPS, stop)

        while True:  # compile + warm up; on a full neighbour list grow it (as the driver does) and redo
            new, _ = chunk(st)
            jax.block_until_ready(new)
            if not int(new.nbrs.overflow):
                break
            st = eqx.tree_at(lambda s: s.nbrs, st, sc.search.reallocate(
                st.particles.position, st.particles.h, eqx.tree_at(lambda s: s.overflow, st.nbrs, new.nbrs.overflow)))
        prepared[name] = (sc, new, chunk)
    rates = {k: [] for k in VARIANTS}
    for _ in range(ROUNDS):
        for name, (sc, st, chunk) in prepared.items():
            c0 = time.process_time()
            new, _ = chunk(st)
            jax.block_until_ready(new)
            cpu = time.process_time() - c0
            if int(new.nbrs.overflow):
                raise RuntimeError(f"{name}: neighbour list overflow during the timed chunk")
            rates[name].append(sc.n_particles * STEPS / cpu)
    base = statistics.median(rates[next(iter(VARIANTS))])
    rows = [f"| {k} | {statistics.median(v) / 1e6:.3f} | {statistics.median(v) / base:.3f} | "
            f"{min(v) / 1e6:.3f}-{max(v) / 1e6:.3f} |" for k, v in rates.items()]
    n = prepared[next(iter(VARIANTS))][0].n_particles
    text = "\n".join([
        "<!-- written by `python experiments/bench_tgv_schemes.py`; do not edit by hand -->",
        f"### Taylor-Green schemes: cost per step ({n} particles, float32, fixed dt)",
        "",
        f"CPU time of a {STEPS}-step compiled chunk, {ROUNDS} rounds interleaved; median and range.",
        "",
        "| scheme | M particle-steps/s | ratio to former | range |",
        "|---|---|---|---|",
        *rows,
        "",
        f"Command: `{' '.join(['python', 'experiments/bench_tgv_schemes.py', *sys.argv[1:]])}` "
        f"(jax {jax.__version__}, {time.strftime('%Y-%m-%d')}; CPU affinity {sorted(os.sched_getaffinity(0))}).",
    ])
    with open(OUT, "w") as f:
        f.write(text + "\n")
    print(text)


if __name__ == "__main__":
    main()
