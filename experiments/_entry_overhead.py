"""The fixed CPU overhead of a run (compilation, start, validation), measured on a short run of the same
scene and options in a fresh process, so that speed-vs-accuracy charts can compare the time stepping.

A run of ``n_frames`` frames to ``t_end`` compiles one chunk of steps per frame interval; the short run
keeps that interval (2 frames to 2 t_end / n_frames), so it compiles the same programs. Its overhead is
its CPU time (``time.process_time`` around ``jsph.simulate``) minus its time stepping without compilation
(``RunSummary.stepping_time``); the stepping CPU of the full run is then its CPU time minus this overhead
(frame output stays in it: it scales with the particles, like the stepping). Results are cached in
``results/validation/entry/overhead.json`` (key: scene, options, n_frames).
"""

from __future__ import annotations

import _timing_env  # noqa: F401,I001  (first: no persistent compilation cache in timed runs)

import json
import os
import subprocess
import sys

CASE = r"""
import json, sys, tempfile, time
import jsph
name, opts, n_frames = sys.argv[1], json.loads(sys.argv[2]), int(sys.argv[3])
t_end = jsph.make_scene(name, **opts).t_end
scene = jsph.make_scene(name, **{**opts, "t_end": 2 * t_end / n_frames})
t0 = time.process_time()
s = jsph.simulate(scene, out=tempfile.mkdtemp(prefix="overhead_"), progress=False, n_frames=2, png=False)
cpu = time.process_time() - t0
print(json.dumps({"cpu": cpu, "stepping": s.stepping_time, "compile": s.compile_time, "steps": s.n_steps,
                  "overhead": cpu - s.stepping_time}))
"""


def overhead(runs_dir: str, scene_name: str, options: dict, n_frames: int) -> dict:
    """{'overhead', 'compile', 'cpu', 'stepping', 'steps'} of the short run (cached)."""
    path = os.path.join(runs_dir, "overhead.json")
    cache = json.load(open(path)) if os.path.exists(path) else {}
    key = json.dumps([scene_name, options, n_frames], sort_keys=True)
    if key not in cache:
        r = subprocess.run([sys.executable, "-c", CASE, scene_name, json.dumps(options), str(n_frames)],
                           capture_output=True, text=True)
        if r.returncode != 0:
            raise RuntimeError(f"overhead run {scene_name} {options}: {r.stderr.strip().splitlines()[-1]}")
        cache[key] = json.loads(r.stdout.strip().splitlines()[-1])
        print(f"  overhead {scene_name} {options}: {cache[key]['overhead']:.1f} s "
              f"(compile {cache[key]['compile']:.1f} s)", flush=True)
        os.makedirs(runs_dir, exist_ok=True)
        with open(path, "w") as f:
            json.dump(cache, f, indent=1, sort_keys=True)
    return cache[key]
