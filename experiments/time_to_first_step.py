"""Time to the first step, cold and warm, for each built-in scene (issue 13, item 5).

"Cold": a fresh process with an empty persistent compilation cache (what a first ``jsph run`` pays);
"warm": a fresh process with the cache the cold run filled (a second ``jsph run`` of the same scene).
Each is a ``jsph run SCENE --t-end T --frames 1`` subprocess with T = 3 reference steps; the figures
are its wall time and the compile time the summary reports (time outside the step chunks), on one
pinned core when run under ``taskset -c 1``. Writes docs/tables/time_to_first_step.md.

    taskset -c 1 python experiments/time_to_first_step.py                       # every built-in scene
    taskset -c 1 python experiments/time_to_first_step.py dam_break taylor_green  # some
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


def _run(scene: str, t_end: float, cache: str) -> float:
    with tempfile.TemporaryDirectory() as out:
        env = {**os.environ, "JSPH_COMPILE_CACHE": cache, "JAX_PLATFORMS": "cpu"}
        t0 = time.perf_counter()
        subprocess.run([sys.executable, "-m", "jsph.cli", "run", scene, "--t-end", repr(t_end), "--frames", "1",
                        "--no-progress", "--out", out], env=env, check=True, capture_output=True, text=True)
        return time.perf_counter() - t0


def main(argv=None) -> int:
    from jsph.scenes import scene_names

    scenes = (sys.argv[1:] if argv is None else argv) or scene_names()
    rows = ["| scene | cold [s] | warm [s] | warm / cold |", "|---|---|---|---|"]
    for scene in scenes:
        t_end = 3 * _dt(scene)
        with tempfile.TemporaryDirectory() as cache:
            cold = _run(scene, t_end, cache)
            warm = _run(scene, t_end, cache)
        rows.append(f"| {scene} | {cold:.1f} | {warm:.1f} | {warm / cold:.2f} |")
        print(rows[-1], flush=True)
    path = os.path.join(os.path.dirname(__file__), "..", "docs", "tables", "time_to_first_step.md")
    with open(path, "w") as fh:
        fh.write("<!-- written by experiments/time_to_first_step.py: wall time of `jsph run SCENE --t-end 3dt "
                 "--frames 1` in a fresh process -->\n" + "\n".join(rows) + "\n")
    print(f"wrote {os.path.normpath(path)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
