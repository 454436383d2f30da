"""jsph's default XLA options (``jsph/xla_options.py``) against XLA's own defaults, side by side in ONE
process (a benchmark, not a test).

    taskset -c 1 python experiments/bench_xla_options.py            # all cases (~6 min)
    taskset -c 1 python experiments/bench_xla_options.py --cases tgv10k --rounds 4

Each case compiles the driver's chunk (``jsph.driver.chunk._chunk``: ``n`` KDK steps of the scene's own
scheme) twice, with ``compiler_options`` = jsph's defaults and with none, then alternates timed chunks of
the two (A B A B ..., ``--rounds`` pairs) from their own states, CPU time (``time.process_time``) per step;
medians and the ratio XLA-defaults / jsph-defaults (> 1: jsph's options are faster). The gradient case
times ``jax.value_and_grad`` of a rollout's final kinetic energy w.r.t. the viscosity the same way.
Alternating inside one process cancels most of the host's drift (this machine is shared and noisy).
Writes docs/tables/xla_options.{csv,md}.
"""

from __future__ import annotations

import argparse
import datetime
import os
import statistics
import sys
import time

from validate_lib import write_rows

HERE = os.path.dirname(os.path.abspath(__file__))
OUT = os.path.join(os.path.dirname(HERE), "docs", "tables", "xla_options")
from jsph.scenes.taylor_green import FORMER_SCHEME  # noqa: E402  (options only: no solver import)

TGV_BENCH = dict(**FORMER_SCHEME, time_step="fixed")  # bench_solver's workload
CASES = {  # name -> (scene, options, steps per chunk)
    "tgv2.5k": ("taylor_green", dict(dx=1 / 50, **TGV_BENCH), 100),
    "tgv10k": ("taylor_green", dict(dx=1 / 100, **TGV_BENCH), 50),
    "tgv40k": ("taylor_green", dict(dx=1 / 200, **TGV_BENCH), 20),
    "dam_break": ("dam_break", dict(), 100),
    "dam_break_fine": ("dam_break", dict(dx=0.00125), 20),  # 5,768 particles (fluid + walls)
    "dam_break_3d": ("dam_break_3d", dict(), 20),
    "grad_tgv2.5k": ("taylor_green", dict(dx=1 / 50), 50),
}


def _forward(scene, steps, options):
    import equinox as eqx
    import jax.numpy as jnp

    from jsph.driver import chunk as C

    state, _ = C.init_run(scene)
    stop = jnp.asarray(jnp.inf, state.time.dtype)
    fn = eqx.filter_jit(C._chunk, compiler_options=options or None)
    args = (scene.scheme, scene.search, scene.stepper, tuple(scene.motions))

    def run(st):
        out, _ = fn(*args, st, scene.params, steps, stop)
        if int(out.nbrs.overflow):
            sys.exit("neighbour overflow: the case needs a larger slack")
        return out
    return run, state


def _gradient(scene, steps, options):
    import equinox as eqx
    import jax

    from jsph.run.rollout import make_rollout

    fn = make_rollout(scene, steps)

    def loss(nu):
        return fn(eqx.tree_at(lambda q: q.viscosity, scene.params, nu)).info.kinetic_energy[-1]
    vg = jax.jit(jax.value_and_grad(loss), compiler_options=options or None)

    def run(nu):
        jax.block_until_ready(vg(nu))
        return nu
    return run, scene.params.viscosity


def case(name: str, rounds: int):
    import jax

    import jsph
    from jsph.xla_options import default_options

    scene_name, opts, steps = CASES[name]
    scene = jsph.make_scene(scene_name, **opts)
    build = _gradient if name.startswith("grad") else _forward
    variants = {"jsph": dict(default_options()), "xla": {}}
    runs, states, compile_s = {}, {}, {}
    for k, options in variants.items():
        runs[k], states[k] = build(scene, steps, options)
        t0 = time.perf_counter()
        states[k] = jax.block_until_ready(runs[k](states[k]))  # compile + first chunk
        compile_s[k] = time.perf_counter() - t0
    per_step = {k: [] for k in variants}
    for _ in range(rounds):
        for k in variants:
            c0 = time.process_time()
            states[k] = jax.block_until_ready(runs[k](states[k]))
            per_step[k].append((time.process_time() - c0) / steps * 1e3)
    med = {k: statistics.median(v) for k, v in per_step.items()}
    return {"case": name, "particles": int(scene.particles.position.shape[0]), "steps": steps,
            "ms_jsph": med["jsph"], "ms_xla": med["xla"], "ratio": med["xla"] / med["jsph"],
            "first_jsph_s": compile_s["jsph"], "first_xla_s": compile_s["xla"]}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", nargs="+", default=list(CASES), choices=list(CASES))
    ap.add_argument("--rounds", type=int, default=8)
    ap.add_argument("--out", default=OUT)
    a = ap.parse_args()
    from jsph.xla_options import default_options

    rows = []
    for name in a.cases:
        rows.append(case(name, a.rounds))
        r = rows[-1]
        print(f"{name}: {r['ms_jsph']:.3f} ms/step with jsph's options, {r['ms_xla']:.3f} with XLA's "
              f"(ratio {r['ratio']:.3f})", flush=True)
    intro = (f"jsph's XLA options {dict(default_options())} vs XLA's defaults, one process, "
             f"{a.rounds} alternating chunk pairs, CPU time per step (median); "
             f"`taskset -c 1 python experiments/bench_xla_options.py`, "
             f"{datetime.date.today().isoformat()}. Ratio > 1: jsph's options are faster. "
             "First call = compile + one chunk (wall). Gradient rows: ms per gradient of the whole "
             "rollout divided by its steps.")
    write_rows(a.out, rows, intro, [
        ("case", "{case}"), ("particles", "{particles:,}"), ("steps per chunk", "{steps}"),
        ("ms/step jsph", "{ms_jsph:.3f}"), ("ms/step XLA", "{ms_xla:.3f}"), ("ratio", "{ratio:.3f}"),
        ("first call jsph s", "{first_jsph_s:.1f}"), ("first call XLA s", "{first_xla_s:.1f}")])


if __name__ == "__main__":
    main()
