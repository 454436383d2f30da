"""Graded against uniform models, the seed's cost table: searching, computing and total time per step.

    taskset -c 1 python experiments/bench_graded.py          # ~6 min: dam break a/80, TC1 r0/dx 20, wedge
    taskset -c 1 python experiments/bench_graded.py --quick  # the default sizes (~3 min)
    python experiments/bench_graded.py --cli [--rounds 2]  # whole `jsph run dam_break --dx a/80`, ~9 min/round
    python experiments/bench_graded.py --cli --cli-dx 0    # the same at the default dx (~2 min a round)

For each scene a uniform model (its default search: the improved linked list) and graded models (``--graded
R``, fixed per-particle h; with the improved linked list, the default before ``nnps=auto``, and with the
balanced ADT, what ``auto`` picks on a graded model of >= 4000 particles) are built with the SAME fixed time
step (the graded model's finest spacing is the uniform one's, so dt and the number of steps to a given time
are the same: the per-step ratio is the total-time ratio). Each model runs in its own process pinned to one
core (CPU time, ``time.process_time``); inside it three variants of the same scanned chunk alternate
(``bench_solver.in_loop_profile``): the full step, the step with the list never rebuilt (searching = the
difference) and the step with no pair stage (the rest); computing = pair terms + rest. Also reported:
particles, neighbour width K (two tiers: K1 + K2 on M tail rows), listed neighbours per fluid row, the padding of the evaluated slots (all rows, both tiers) and
the cost per particle-step. Writes docs/tables/bench_graded.md (docs/benchmarks.md shows it).

``--cli``: the performance issue's target run, whole ``jsph run dam_break --dx 0.000714375`` processes
(CLI defaults, the scene's t_end) uniform and ``--graded 3`` with the improved linked list and with the
ADT (``nnps=auto`` picks one of them by the model's size: the table says which), interleaved rounds, each
pinned to one core: CPU time, compile time, reallocations and the front error against Martin & Moyce
(docs/tables/bench_graded_cli.md; ``--cli-dx 0``: the default size, bench_graded_cli_default.md).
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
OUT = os.path.join(ROOT, "docs", "tables", "bench_graded.md")
OUT_CLI = os.path.join(ROOT, "docs", "tables", "bench_graded_cli.md")
OUT_CLI_DEFAULT = os.path.join(ROOT, "docs", "tables", "bench_graded_cli_default.md")
A80 = 0.000714375  # the dam break's a / 80

CASES = {  # scene -> (full-size options, quick options, graded ratio)
    "dam_break": ({"dx": 0.000714375}, {}, 3.0),
    "hysing_tc1": ({"dx": 0.0125}, {}, 2.0),
    "wedge_asymmetric": ({}, {"dx": 0.02}, 3.0),
}


def worker(scene: str, opts: dict, steps: int):
    import jax
    import jax.numpy as jnp
    import numpy as np

    import jsph
    from jsph.driver.chunk import init_run
    from jsph.driver.chunk import run_chunk as _driver_chunk

    sys.path.insert(0, HERE)
    from bench_solver import in_loop_profile

    import dataclasses

    # the per-step cost of a long run: two neighbour tiers (what "auto" takes from 5e7 particle-steps)
    sc = dataclasses.replace(jsph.make_scene(scene, time_step="fixed", **opts), neighbor_tiers=2)
    st, _ = init_run(sc)
    no_stop = jnp.asarray(jnp.inf, st.time.dtype)

    def run_chunk(scheme, search, dt, state, params, n):
        return _driver_chunk(scheme, search, sc.stepper, sc.motions, state, params, n, no_stop)

    st, info = run_chunk(sc.scheme, sc.search, sc.dt, st, sc.params, steps)  # compile + settle the list
    jax.block_until_ready(st)
    if int(st.nbrs.overflow):
        raise SystemExit(f"{scene} {opts}: neighbour overflow in the warm-up chunk")
    prof = in_loop_profile(sc, st, steps, run_chunk)
    nb = st.nbrs
    n, k = nb.idx.shape[0], nb.max_neighbors
    nf = sc.scheme.n_fluid
    counts = np.asarray(nb.counts())
    listed = counts[:nf]
    res = dict(
        scene=scene,
        opts=opts,
        n=n,
        n_fluid=nf,
        K=k,
        listed_mean=float(listed.mean()),
        listed_max=int(listed.max()),
        tiers=list(nb.tiers),
        padding=float(1 - counts.sum() / nb.slots),  # of the slots evaluated (both tiers, all rows)
        dt=float(sc.dt),
        rebuild_rate=float(np.asarray(info.rebuilt).mean()),
        search=type(sc.search).__name__,
        h_mode=str(sc.scheme.h_mode.value),
        **prof,
    )
    print("JSON " + json.dumps(res))


def _k(r):
    t = r.get("tiers") or [r["K"], 0, 0]
    return f"{r['K']} ({t[0]}+{t[2]} on {t[1]:,})" if t[1] else str(r["K"])


def run_case(scene, opts, steps):
    cmd = [
        "taskset",
        "-c",
        os.environ.get("JSPH_BENCH_CORE", "1"),
        sys.executable,
        __file__,
        "--worker",
        scene,
        json.dumps(opts),
        str(steps),
    ]
    out = subprocess.run(
        cmd, capture_output=True, text=True, env=dict(os.environ, JAX_PLATFORMS="cpu"), timeout=3600
    )
    for line in out.stdout.splitlines():
        if line.startswith("JSON "):
            return json.loads(line[5:])
    raise RuntimeError(f"worker {scene} {opts} failed: {out.stderr[-2000:]}")


CLI_RUNS = [
    ("uniform", []),
    ("graded 3, improved linked list", ["--graded", "3", "--nnps", "improved_linked_list"]),
    ("graded 3, adt", ["--graded", "3", "--nnps", "adt"]),
]


def cli_case(extra: list, out_dir: str, dx: float) -> dict:
    """One ``jsph run dam_break --dx DX`` (dx 0: the scene's default; CLI defaults otherwise) pinned to one
    core: CPU time of the whole process and what the run reports (steps, compile, reallocations, the front
    against Martin & Moyce)."""
    import re
    import resource

    cmd = [
        "taskset",
        "-c",
        os.environ.get("JSPH_BENCH_CORE", "1"),
        "jsph",
        "run",
        "dam_break",
        *(["--dx", repr(dx)] if dx > 0 else []),
        *extra,
        "--out",
        out_dir,
    ]
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    out = subprocess.run(
        cmd, capture_output=True, text=True, env=dict(os.environ, JAX_PLATFORMS="cpu"), timeout=3600
    )
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    text = out.stdout + out.stderr
    if out.returncode:
        raise RuntimeError(f"{' '.join(cmd)} failed: {text[-2000:]}")

    def num(pattern):
        return float(re.search(pattern, text).group(1))

    return dict(
        cpu_s=(after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime),
        wall_s=num(r"wall time ([0-9.]+) s"),
        compile_s=num(r"compiling in all ([0-9.]+) s"),
        steps=int(num(r"([0-9]+) steps to t")),
        n=int(num(r"dam_break: ([0-9]+) particles")),
        reallocations=int(num(r"([0-9]+) reallocations")),
        front_error=num(r"front_mean_rel_error = ([0-9.]+)"),
        k_final=max([int(k) for k in re.findall(r"enlarged to ([0-9]+)", text)] or [0]),
    )


def cli_table(results: dict) -> str:
    lines = [
        "| model | particles | steps | CPU s (per round) | CPU / uniform (median) | compiling s | "
        "reallocations (K at the end) | front error vs Martin & Moyce (mean) |",
        "|---|---|---|---|---|---|---|---|",
    ]
    u = statistics.median(r["cpu_s"] for r in results["uniform"])
    for label, rs in results.items():
        r0 = rs[0]
        cpu = " / ".join(f"{r['cpu_s']:.0f}" for r in rs)
        ks = ", ".join(f"{r['reallocations']} ({r['k_final'] or '-'})" for r in rs)
        lines.append(
            f"| {label} | {r0['n']:,} | {r0['steps']:,} | {cpu} | "
            f"{statistics.median(r['cpu_s'] for r in rs) / u:.2f} | "
            + " / ".join(f"{r['compile_s']:.0f}" for r in rs)
            + f" | {ks} | "
            + " / ".join(f"{r['front_error'] * 100:.2f} %" for r in rs)
            + " |"
        )
    return "\n".join(lines)


def run_cli(rounds: int, out: str, dx: float, warm: bool = False):
    """The issue's target run: ``jsph run dam_break --dx a/80`` uniform against ``--graded 3``, interleaved.
    ``warm``: with a persistent compilation cache (a temporary directory) that one run of each model filled first
    (a user's second run of the same scene; the graded model with the default search only)."""
    import tempfile

    import jax

    runs = [CLI_RUNS[0], ("graded 3 (default search)", ["--graded", "3"])] if warm else CLI_RUNS
    results = {label: [] for label, _ in runs}
    t0 = time.time()
    with tempfile.TemporaryDirectory() as tmp:
        if warm:
            os.environ["JSPH_COMPILE_CACHE"] = os.path.join(tmp, "xla")
            for label, extra in runs:
                res = cli_case(extra, os.path.join(tmp, f"fill_{label[:7].strip()}"), dx)
                print(f"fill {label:32s} CPU {res['cpu_s']:.1f} s, compile {res['compile_s']:.1f} s", flush=True)
        for r in range(rounds):
            for label, extra in runs:
                res = cli_case(extra, os.path.join(tmp, f"{r}_{len(results[label])}_{label[:7].strip()}"), dx)
                results[label].append(res)
                print(
                    f"round {r + 1} {label:32s} CPU {res['cpu_s']:.1f} s, compile {res['compile_s']:.1f} s, "
                    f"{res['reallocations']} reallocations, front {res['front_error'] * 100:.2f} %",
                    flush=True,
                )
    import jsph

    picked = jsph.make_scene("dam_break", graded=3, **({"dx": dx} if dx > 0 else {})).options["nnps"]
    text = (
        f"<!-- written by `python experiments/bench_graded.py --cli{' --warm' if warm else ''}`; do not edit by "
        "hand -->\n"
        + (f"`jsph run dam_break --dx {dx!r}`" if dx > 0 else "`jsph run dam_break` (the default dx = a/25)")
        + " (t_end the scene's default, T = 3.2) with CLI defaults, "
        "uniform and `--graded 3`, each run pinned to one core, CPU time of the whole process (compiles, "
        f"output and picture included), {rounds} interleaved round(s). The default `--nnps auto` picks "
        f"`{picked}` for this graded model (``jsph.scenes._scene.auto_nnps``)."
        + (" WARM: every run finds its programs in a persistent compilation cache that one run of each model "
           "filled before the rounds (what a user's second run of the scene pays; the cache is on by default)."
           if warm else "")
        + "\n\n"
        + cli_table(results)
        + "\n\n"
        + f"Command: `python experiments/bench_graded.py --cli --rounds {rounds}{' --warm' if warm else ''}"
        + (f" --cli-dx {dx!r}" if dx != A80 else "")
        + f"` (jax {jax.__version__}, "
        + f"{os.cpu_count()} CPU cores, {time.strftime('%Y-%m-%d')}, {time.time() - t0:.0f} s).\n"
    )
    with open(out, "w") as f:
        f.write(text)
    print(text)


def models(base: dict, ratio: float):
    return [
        ("uniform", dict(base)),
        (f"graded {ratio:g}, improved linked list", dict(base, graded=ratio, nnps="improved_linked_list")),
        (f"graded {ratio:g}, adt", dict(base, graded=ratio, nnps="adt")),
    ]


def table(rows) -> str:
    lines = [
        "| scene | model | particles (fluid) | K (K1+K2 on M rows) | listed / fluid row (max) | slot padding | "
        "searching ms/step | computing ms/step (pairs + rest) | total ms/step | total / uniform | "
        "us / particle-step | per particle-step / uniform |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    uni = {}
    for label, r in rows:
        per = r["profile_step_s"] / r["n"] * 1e6
        if label == "uniform":
            uni[r["scene"]] = (r["profile_step_s"], per)
        u_step, u_per = uni[r["scene"]]
        comp = r["profile_pairs_s"] + r["profile_rest_s"]
        lines.append(
            f"| {r['scene']} | {label} | {r['n']:,} ({r['n_fluid']:,}) | {_k(r)} | {r['listed_mean']:.1f} "
            f"({r['listed_max']}) | {r['padding'] * 100:.0f} % | {r['profile_build_s'] * 1e3:.2f} | "
            f"{comp * 1e3:.2f} ({r['profile_pairs_s'] * 1e3:.2f} + {r['profile_rest_s'] * 1e3:.2f}) | "
            f"{r['profile_step_s'] * 1e3:.2f} | {r['profile_step_s'] / u_step:.2f} | {per:.3f} | {per / u_per:.2f} |"
        )
    return "\n".join(lines)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--worker", nargs=3, metavar=("SCENE", "OPTS", "STEPS"))
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--steps", type=int, default=50)
    ap.add_argument("--out", default=None)
    ap.add_argument("--cli", action="store_true", help="the full CLI runs of the dam break at a/80 instead")
    ap.add_argument("--rounds", type=int, default=2)
    ap.add_argument("--cli-dx", type=float, default=A80, help="dx of the --cli runs (0: the scene's default)")
    ap.add_argument("--warm", action="store_true", help="--cli with a filled persistent compilation cache")
    a = ap.parse_args()
    if a.worker:
        worker(a.worker[0], json.loads(a.worker[1]), int(a.worker[2]))
        return
    if a.cli:
        out = a.out or (OUT_CLI if a.cli_dx == A80 else OUT_CLI_DEFAULT)
        if a.warm and not a.out:
            out = out.replace(".md", "_warm.md")
        run_cli(a.rounds, out, a.cli_dx, warm=a.warm)
        return
    a.out = a.out or OUT
    import jax

    rows = []
    t0 = time.time()
    for scene, (full, quick, ratio) in CASES.items():
        for label, opts in models(quick if a.quick else full, ratio):
            r = run_case(scene, opts, a.steps)
            rows.append((label, r))
            print(
                f"{scene:12s} {label:26s} N {r['n']:6d} K {r['K']} step {r['profile_step_s'] * 1e3:.2f} ms "
                f"(search {r['profile_build_s'] * 1e3:.2f}, pairs {r['profile_pairs_s'] * 1e3:.2f})",
                flush=True,
            )
    text = (
        "<!-- written by `python experiments/bench_graded.py"
        + (" --quick" if a.quick else "")
        + "`; do not edit by hand -->\n"
        + "One process per model, pinned core, CPU time per step inside a scanned chunk of "
        + f"{a.steps} steps, the same fixed dt for every model of a scene (medians of 3 alternating rounds; "
        + "searching = full step - step with the list never rebuilt, computing = the rest).\n\n"
        + table(rows)
        + "\n\n"
        + f"Command: `python experiments/bench_graded.py{' --quick' if a.quick else ''}` (jax {jax.__version__}, "
        + f"{os.cpu_count()} CPU cores, {time.strftime('%Y-%m-%d')}, {time.time() - t0:.0f} s).\n"
    )
    with open(a.out, "w") as f:
        f.write(text)
    print(text)


if __name__ == "__main__":
    main()
