"""Water-entry performance on this machine: a ~100k-particle 2D wedge and a >= 1M-particle graded 3D capsule.

    taskset -c 1 python experiments/entry_performance.py          # ~10 min, ~20 GB peak (the capsule)
    taskset -c 1 python experiments/entry_performance.py --quick  # small sizes (~1 min; entry_performance_quick.md)

Each case runs in its own process (peak RSS per case, ``resource.getrusage``): the scene is built, the
rollout function made (host neighbour allocation), called once (compile + run) and called again (run
only: its CPU time / (n_steps + 3) is the time per step; the start evaluates the forces three times,
twice for the body's added-mass coupling). Cases:

* ``wedge_drop`` uniform, dx = 0.005 m (114,980 particles), 20 steps.
* ``capsule_3d`` graded 3 (variable h, ADT search), dx_min = 0.046 m: 1,154,399 particles (1,052,145
  fluid), 4 steps. A uniform model at that dx would hold ~5.2 M fluid particles.

Writes docs/tables/entry_performance.md with the time per step, us per particle-step, the neighbour-list
width K, peak memory, and the extrapolation to the seed's 13.8 M-particle capsule (memory and time
scale with N K at the same grading).
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys

import validate_lib as vl

CASE = r"""
import json, resource, sys, time
import jax, jsph
name, n, opts = sys.argv[1], int(sys.argv[2]), json.loads(sys.argv[3])
t = time.process_time()
s = jsph.make_scene(name, time_step="fixed", **opts)
build = time.process_time() - t
t = time.process_time(); fn = jsph.make_rollout(s, n); alloc = time.process_time() - t
t = time.process_time(); out = fn(s.params); jax.block_until_ready(out.final.position); first = time.process_time() - t
t = time.process_time(); out = fn(s.params); jax.block_until_ready(out.final.position); second = time.process_time() - t
print(json.dumps({"n": int(s.particles.n), "n_fluid": int(s.scheme.n_fluid), "K": int(fn.nbrs.idx.shape[1]),
                  "steps": n, "build_s": build, "alloc_s": alloc, "first_s": first, "second_s": second,
                  "step_s": second / (n + 3), "us_per_particle_step": 1e6 * second / ((n + 3) * s.particles.n),
                  "peak_rss_gb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1e6,
                  "overflow": int(out.overflow), "bad": int(out.bad)}))
"""

SEED_N = 13.8e6


def _case(name: str, n: int, opts: dict) -> dict:
    r = subprocess.run([sys.executable, "-c", CASE, name, str(n), json.dumps(opts)], capture_output=True, text=True)
    if r.returncode != 0:
        raise RuntimeError(f"{name} {opts}: {r.stderr.strip().splitlines()[-1] if r.stderr else r.returncode}")
    return json.loads(r.stdout.strip().splitlines()[-1])


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    args = ap.parse_args(argv)
    cases = ([("wedge_drop", 5, {"dx": 0.02}), ("capsule_3d", 2, {"dx": 0.2, "graded": 3.0, "nnps": "adt"})]
             if args.quick else
             [("wedge_drop", 20, {"dx": 0.005}), ("capsule_3d", 4, {"dx": 0.046, "graded": 3.0, "nnps": "adt"})])
    rows, res = [], {}
    for name, n, opts in cases:
        r = _case(name, n, opts)
        res[name] = r
        print(name, opts, json.dumps(r), flush=True)
        rows.append([name, ", ".join(f"{k}={v}" for k, v in opts.items()), f"{r['n']:,} ({r['n_fluid']:,})",
                     str(r["K"]), f"{r['build_s']:.1f}", f"{r['alloc_s']:.1f}", f"{r['first_s'] - r['second_s']:.0f}",
                     f"{r['step_s']:.3g}", f"{r['us_per_particle_step']:.2f}", f"{r['peak_rss_gb']:.2f}",
                     "ok" if not (r["overflow"] or r["bad"]) else f"overflow {r['overflow']} bad {r['bad']}"])
    cap = res["capsule_3d"]
    scale = SEED_N / cap["n"]
    text = ("One process per case, pinned core, CPU time (`time.process_time`); time per step = the second call's "
            "CPU time / (steps + 3 start evaluations).\n\n"
            + vl.md_table(["scene", "options", "particles (fluid)", "K", "build s", "list alloc. s",
                           "compile s (1st - 2nd call)", "s / step", "us / particle-step", "peak RSS GB", "flags"],
                          rows)
            + f"\n\nSeed-size capsule (13.8 M particles, the same grading and K): memory ~ "
              f"{cap['peak_rss_gb'] * scale:.0f} GB, {cap['step_s'] * scale:.0f} s per step on one core of this "
              f"machine (linear in N K; scaled from the {cap['n']:,}-particle row).\n")
    vl.write_table("entry_performance_quick" if args.quick else "entry_performance", text, "python experiments/entry_performance.py"
                   + (" --quick" if args.quick else ""))
    return 0


if __name__ == "__main__":
    sys.exit(main())
