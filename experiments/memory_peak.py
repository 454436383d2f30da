"""Measured peak memory of real runs vs the up-front estimate of ``jsph.memory`` (issue 15).

Each case is a real ``jsph run`` subprocess (a few steps: the peak is reached by the first chunk);
its peak RSS comes from ``resource.getrusage(RUSAGE_CHILDREN)``. The table lists the particles, the
measured peak, the estimate ``check_scene_size`` makes before building anything, and their ratio
(the estimate must stay above 1.0x so that a run it lets through fits; a few tens of percent
above is the intended margin). Writes docs/tables/memory_peak.md.

    python experiments/memory_peak.py            # all cases (~6 min on one core)
    python experiments/memory_peak.py --quick    # the two small cases
"""

from __future__ import annotations

import _timing_env  # noqa: F401,I001  (first: no persistent compilation cache in timed runs)

import os
import re
import resource
import subprocess
import sys
import tempfile

CASES = [("dam_break", 3.6e-4, 2e-4), ("dam_break", 1.8e-4, 2e-4), ("dam_break", 6e-5, 1e-5),
         ("dam_break", 4.2e-5, 1e-5), ("dam_break_3d", 0.02, 2e-3), ("dam_break_3d", 0.012, 2e-3)]


def _estimate(scene: str, dx: float) -> tuple[int, float]:
    """(estimated particles, estimated bytes) exactly as the scene's preflight computes them."""
    import jsph.memory as mem
    from jsph.scenes import scene_module

    captured = {}

    class _Stop(Exception):
        pass

    def spy(estimate, what):  # the preflight's check: record, and stop before anything is built
        captured["bytes"] = float(sum(estimate.values()))
        raise _Stop

    real_check, real_est = mem.check_memory, mem.estimate_particles

    def est(*a, **k):
        captured["n"] = real_est(*a, **k)
        return captured["n"]

    mem.check_memory, mem.estimate_particles = spy, est
    try:
        try:
            scene_module(scene).build(dx=dx)
        except _Stop:
            pass
    finally:
        mem.check_memory, mem.estimate_particles = real_check, real_est
    return captured["n"], captured["bytes"]


def _measure(scene: str, dx: float, t_end: float) -> tuple[int, float]:
    with tempfile.TemporaryDirectory() as out:
        before = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
        r = subprocess.run([sys.executable, "-m", "jsph.cli", "run", scene, "--dx", str(dx), "--t-end", str(t_end),
                            "--frames", "1", "--no-progress", "--out", out, "--max-memory", "1T"],
                           capture_output=True, text=True, check=True)
        peak_kb = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
    if peak_kb <= before:
        raise RuntimeError("ru_maxrss of children did not grow: run the cases in increasing size")
    n = int(re.search(r"(\d+) particles", r.stdout).group(1))
    return n, peak_kb * 1024.0


def main(argv=None) -> int:
    quick = "--quick" in (argv or sys.argv[1:])
    cases = CASES[:2] if quick else CASES
    rows = ["| scene | dx | particles (run) | particles (estimate) | peak RSS | estimate | estimate / peak |",
            "|---|---|---|---|---|---|---|"]
    for scene, dx, t_end in sorted(cases, key=lambda c: _estimate(c[0], c[1])[1]):
        n_est, b_est = _estimate(scene, dx)
        n, peak = _measure(scene, dx, t_end)
        rows.append(f"| {scene} | {dx:g} | {n:,} | {n_est:,} | {peak / 2**30:.2f} GiB | {b_est / 2**30:.2f} GiB | "
                    f"{b_est / peak:.2f} |")
        print(rows[-1], flush=True)
    path = os.path.join(os.path.dirname(__file__), "..", "docs", "tables", "memory_peak.md")
    with open(path, "w") as fh:
        fh.write("<!-- written by experiments/memory_peak.py -->\n" + "\n".join(rows) + "\n")
    print(f"wrote {os.path.normpath(path)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
