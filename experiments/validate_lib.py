"""Helpers shared by the ``experiments/validate_*.py`` scripts (not an experiment itself).

Each validation script runs jsph scenes at a few resolutions, prints its numbers, and writes
``docs/tables/validation_<name>.md`` and ``docs/figures/validation_<name>.png`` (shown by
``docs/validation.md``). Runs go to ``results/validation/<name>/`` (git-ignored).
"""

from __future__ import annotations

import _timing_env  # noqa: F401,I001  (first: no persistent compilation cache in timed runs)

import math
import os
import platform
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
TABLES = os.path.join(ROOT, "docs", "tables")
FIGURES = os.path.join(ROOT, "docs", "figures")
RUNS = os.path.join(ROOT, "results", "validation")


def run(scene, name: str, tag: str, **kw):
    """``jsph.simulate`` into results/validation/<name>/<tag>/ without progress bar; prints a line."""
    import jsph

    out = os.path.join(RUNS, name, tag)
    t0 = time.perf_counter()
    kw.setdefault("png", False)
    s = jsph.simulate(scene, out=out, progress=False, **kw)
    import json

    import h5py

    with h5py.File(s.h5_path, "a") as f:  # so that --reuse can quote the timing
        f.attrs["validation_timing"] = json.dumps(
            {"wall_time": s.wall_time, "particle_steps_per_s": s.particle_steps_per_s}
        )
    print(
        f"  [{name} {tag}] {scene.particles.n} particles ({scene.scheme.n_fluid} fluid), {s.n_steps} steps, "
        f"{time.perf_counter() - t0:.0f} s wall, {s.particle_steps_per_s / 1e6:.3f} M particle-steps/s"
        + (f"  STOPPED: {s.stopped}" if s.stopped else ""),
        flush=True,
    )
    return s


def previous_run(scene, name: str, tag: str):
    """The summary of an earlier ``run`` (same folder), rebuilt from its HDF5 file and its recorded timing."""
    import json
    import types

    import h5py

    path = os.path.join(RUNS, name, tag, f"{scene.name}.h5")
    with h5py.File(path, "r") as f:
        t = f["time"][:]
        timing = json.loads(f.attrs.get("validation_timing", "{}"))
        # the step count of the last frame (adaptive dt: not t / dt); older files without it: t / dt
        steps = f["diagnostics/step"][t.size - 1] if "diagnostics/step" in f else float(t[-1]) / scene.dt
    print(f"  [{name} {tag}] reusing {os.path.relpath(path, ROOT)}")
    return types.SimpleNamespace(
        h5_path=path,
        n_steps=round(float(steps)),
        wall_time=timing.get("wall_time", float("nan")),
        particle_steps_per_s=timing.get("particle_steps_per_s", float("nan")),
        stopped=None,
        validation=scene.validate(path),
    )


def fitted_order(h, err) -> float:
    """Least-squares slope of log(err) against log(h) (the observed convergence order)."""
    h, err = np.asarray(h, float), np.asarray(err, float)
    ok = (err > 0) & np.isfinite(err)
    if ok.sum() < 2:
        return float("nan")
    return float(np.polyfit(np.log(h[ok]), np.log(err[ok]), 1)[0])


def fmt(v, digits=4) -> str:
    """Table cell: strings as is, ints as ints, floats to ``digits`` significant digits, NaN as '-'."""
    if isinstance(v, str):
        return v
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "-"
    if isinstance(v, (int, np.integer)) and not isinstance(v, bool):
        return str(int(v))
    return f"{float(v):.{digits}g}"


def md_table(header, rows) -> str:
    out = ["| " + " | ".join(header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    out += ["| " + " | ".join(fmt(c) for c in r) + " |" for r in rows]
    return "\n".join(out)


def environment() -> str:
    import jax

    return (
        f"jax {jax.__version__} ({jax.default_backend()}), Python {platform.python_version()}, "
        f"{os.cpu_count()} CPU cores, {time.strftime('%Y-%m-%d')}"
    )


def write_table(name: str, text: str, command: str):
    os.makedirs(TABLES, exist_ok=True)
    path = os.path.join(TABLES, f"validation_{name}.md")
    with open(path, "w") as f:
        f.write(f"<!-- written by `{command}`; do not edit by hand -->\n")
        f.write(text.rstrip() + "\n\n")
        f.write(f"Command: `{command}` ({environment()}).\n")
    print(f"wrote {os.path.relpath(path, ROOT)}")
    return path


def write_rows(base: str, rows: list[dict], intro: str, columns: list[tuple[str, str]]) -> None:
    """BASE.csv (every key of the row dicts, full precision) and BASE.md (``intro``, then a
    table of ``columns``: (heading, format spec applied to the row dict, e.g. "{ratio:.2f}"))."""
    keys = list(rows[0])
    with open(base + ".csv", "w") as f:
        f.write(",".join(keys) + "\n")
        for r in rows:
            f.write(",".join(str(r[k]) for k in keys) + "\n")
    with open(base + ".md", "w") as f:
        f.write(intro.rstrip() + "\n\n")
        f.write("| " + " | ".join(h for h, _ in columns) + " |\n|" + "---|" * len(columns) + "\n")
        for r in rows:
            f.write("| " + " | ".join(spec.format(**r) for _, spec in columns) + " |\n")
    print("wrote", base + ".csv", base + ".md")


def figure_path(name: str) -> str:
    os.makedirs(FIGURES, exist_ok=True)
    return os.path.join(FIGURES, f"validation_{name}.png")


def pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt
