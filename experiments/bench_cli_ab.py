"""A whole `jsph run` from two checkouts side by side: CPU time of the process on one pinned core, interleaved.

    git worktree add /tmp/jsph_old <previous commit>
    python experiments/bench_cli_ab.py --old /tmp/jsph_old --tag graded_a80 -- dam_break --dx 0.000714375 --graded 3

Each round runs the old checkout, then this one (``taskset -c $JSPH_BENCH_CORE``, default core 1), with the
same arguments after ``--``; the CPU time is the child's user + system time (compiles, output and picture
included), and the figures the run reports (wall, compiling, particle-steps/s, reallocations, the front error
where the scene has one) come from its summary. Writes ``docs/tables/bench_cli_ab_<tag>.md``.
"""

from __future__ import annotations

import _timing_env  # noqa: F401,I001  (first: no persistent compilation cache in timed runs)

import argparse
import json
import os
import re
import resource
import statistics
import subprocess
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
SUMMARY = re.compile(r"wall time ([\d.]+) s .*compiling in all ([\d.]+) s\), ([\d.]+) M particle-steps/s, "
                     r"\d+ neighbour builds, (\d+) realloc")


def run_once(tree: str, args: list[str], core: str) -> dict:
    code = (f"import sys; sys.path.insert(0, {tree!r}); from jsph.cli import main; "
            "sys.argv = ['jsph'] + sys.argv[1:]; sys.exit(main())")
    with tempfile.TemporaryDirectory() as out:
        cmd = ["taskset", "-c", core, sys.executable, "-c", code, "run", *args, "--out", out]
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        proc = subprocess.run(cmd, capture_output=True, text=True, env=dict(os.environ, JAX_PLATFORMS="cpu"))
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
    text = proc.stdout + proc.stderr
    m = SUMMARY.search(text)
    if proc.returncode or m is None:
        raise RuntimeError(f"{tree}: jsph run {' '.join(args)} failed:\n{text[-2000:]}")
    front = re.search(r"front_mean_rel_error = ([\d.]+)", text)
    return dict(cpu=(after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime),
                wall=float(m.group(1)), compile=float(m.group(2)), rate=float(m.group(3)),
                realloc=int(m.group(4)), front=float(front.group(1)) if front else None)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--old", required=True, help="the other checkout (a git worktree of the previous commit)")
    ap.add_argument("--tag", required=True, help="table name: docs/tables/bench_cli_ab_<tag>.md")
    ap.add_argument("--rounds", type=int, default=2)
    ap.add_argument("run_args", nargs=argparse.REMAINDER, help="after --: the arguments of `jsph run`")
    a = ap.parse_args()
    args = [x for x in a.run_args if x != "--"]
    if not args:
        ap.error("give the `jsph run` arguments after --, e.g. -- dam_break --graded 3")
    core = os.environ.get("JSPH_BENCH_CORE", "1")
    trees = {"previous": os.path.abspath(a.old), "this": ROOT}
    rev = {k: subprocess.run(["git", "-C", t, "rev-parse", "--short", "HEAD"], capture_output=True,
                             text=True).stdout.strip() for k, t in trees.items()}
    res = {k: [] for k in trees}
    t0 = time.time()
    for r in range(a.rounds):
        for k, tree in trees.items():
            row = run_once(tree, args, core)
            res[k].append(row)
            print(f"round {r + 1} {k}: {json.dumps(row)}", flush=True)
    med = {k: {f: statistics.median(x[f] for x in v) for f in ("cpu", "compile", "wall", "rate")}
           for k, v in res.items()}
    lines = [f"<!-- written by `python experiments/bench_cli_ab.py`; do not edit by hand -->",
             f"`jsph run {' '.join(args)}` from two checkouts, {a.rounds} interleaved round(s), each pinned to core "
             f"{core}; CPU time of the whole process (compiles, output and picture included); "
             f"{time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}, {time.time() - t0:.0f} s.", "",
             "| checkout | CPU s (per round) | CPU (median) | compiling s (per round) | M particle-steps/s | "
             "reallocations | front error (mean) |", "|---|---|---|---|---|---|---|"]
    for k, v in res.items():
        fronts = sorted({f"{x['front'] * 100:.2f} %" for x in v if x["front"] is not None}) or ["-"]
        cpu = " / ".join(f"{x['cpu']:.1f}" for x in v)
        comp = " / ".join(f"{x['compile']:.1f}" for x in v)
        rate = " / ".join(f"{x['rate']:.2f}" for x in v)
        realloc = " / ".join(str(x["realloc"]) for x in v)
        where = f"{rev[k] or '?'}, working tree" if k == "this" else (rev[k] or "?")
        lines.append(f"| {k} ({where}) | {cpu} | {med[k]['cpu']:.1f} | {comp} | {rate} | {realloc} | "
                     f"{', '.join(fronts)} |")
    ratio = med["this"]["cpu"] / med["previous"]["cpu"]
    lines += ["", f"CPU this / previous (medians): **{ratio:.2f}x**; compiling {med['previous']['compile']:.1f} -> "
              f"{med['this']['compile']:.1f} s."]
    path = os.path.join(ROOT, "docs", "tables", f"bench_cli_ab_{a.tag}.md")
    with open(path, "w") as f:
        f.write("\n".join(lines) + "\n")
    print("\n".join(lines))
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
