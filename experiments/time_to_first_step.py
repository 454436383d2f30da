"""Time to the first step, cold and warm, for each built-in scene (issue 13, item 5).

"Cold": a fresh process with an empty persistent compilation cache (what a first ``jsph run`` pays);
"warm": a fresh process with the cache the cold run filled (a second ``jsph run`` of the same scene).
Each is a ``jsph run SCENE --t-end T --frames 1`` subprocess with T = 3 reference steps; the figures
are its wall time and the compile time the summary reports (time outside the step chunks), on one
pinned core when run under ``taskset -c 1``. Writes docs/tables/time_to_first_step.md.

    taskset -c 1 python experiments/time_to_first_step.py                       # every built-in scene
    taskset -c 1 python experiments/time_to_first_step.py dam_break taylor_green  # some
    taskset -c 1 python experiments/time_to_first_step.py --old /tmp/wt_prev     # and a previous checkout's
                                                                                 # times, interleaved scene by scene
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import time


def _dt(scene: str) -> float:
    import jsph

    return float(jsph.make_scene(scene).dt)


def _run(scene: str, t_end: float, cache: str, tree: str | None = None) -> float:
    with tempfile.TemporaryDirectory() as out:
        env = {**os.environ, "JSPH_COMPILE_CACHE": cache, "JAX_PLATFORMS": "cpu"}
        if tree:  # that checkout's jsph first on the path
            env["PYTHONPATH"] = os.pathsep.join([tree] + ([env["PYTHONPATH"]] if env.get("PYTHONPATH") else []))
        t0 = time.perf_counter()
        subprocess.run([sys.executable, "-m", "jsph.cli", "run", scene, "--t-end", repr(t_end), "--frames", "1",
                        "--no-progress", "--out", out], env=env, check=True, capture_output=True, text=True)
        return time.perf_counter() - t0


def main(argv=None) -> int:
    from jsph.scenes import scene_names

    args = list(sys.argv[1:] if argv is None else argv)
    old = None
    if "--old" in args:
        k = args.index("--old")
        old = os.path.abspath(args[k + 1])
        del args[k:k + 2]
    scenes = args or scene_names()
    if old:
        rows = ["| scene | cold [s] | warm [s] | warm / cold | previous cold [s] | previous warm [s] | cold / previous |",
                "|---|---|---|---|---|---|---|"]
    else:
        rows = ["| scene | cold [s] | warm [s] | warm / cold |", "|---|---|---|---|"]
    for scene in scenes:
        t_end = 3 * _dt(scene)
        times = {}
        for tree in ([None, old] if old else [None]):  # this checkout first, then the previous one, per scene
            with tempfile.TemporaryDirectory() as cache:
                times[tree] = (_run(scene, t_end, cache, tree), _run(scene, t_end, cache, tree))
        cold, warm = times[None]
        row = f"| {scene} | {cold:.1f} | {warm:.1f} | {warm / cold:.2f} |"
        if old:
            row += f" {times[old][0]:.1f} | {times[old][1]:.1f} | {cold / times[old][0]:.2f} |"
        rows.append(row)
        print(rows[-1], flush=True)
    path = os.path.join(os.path.dirname(__file__), "..", "docs", "tables", "time_to_first_step.md")
    with open(path, "w") as fh:
        fh.write("<!-- written by experiments/time_to_first_step.py: wall time of `jsph run SCENE --t-end 3dt "
                 "--frames 1` in a fresh process -->\n" + "\n".join(rows) + "\n")
    print(f"wrote {os.path.normpath(path)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
