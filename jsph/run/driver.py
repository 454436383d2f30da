"""Host-side run loop: jitted scan chunks, neighbour reallocation, blow-up stop, frames, progress.

    simulate(scene, out="results", t_end=None, n_frames=50) -> RunSummary

Per chunk (one output frame): run the jitted chunk from a saved start state; if the neighbour
list overflowed anywhere in the chunk, reallocate larger capacities on the host and rerun the
chunk from its saved start (nothing is silently truncated); if any step flagged a blow-up, stop
with a message naming the step, time and number of particles, keeping every good frame on disk
(the HDF5 file is flushed after every frame, so it stays readable after a crash).
"""

from __future__ import annotations

import dataclasses
import math
import os
import time as _time

import equinox as eqx
import numpy as np

from ..io.hdf5 import FrameWriter
from ..neighbors import describe_overflow
from .chunk import init_state, run_chunk
from .errors import SimulationError, describe_bad


@dataclasses.dataclass
class RunSummary:
    scene: str
    n_particles: int
    n_fluid: int
    n_steps: int
    t_end: float
    wall_time: float
    compute_time: float
    particle_steps_per_s: float
    n_reallocations: int
    n_neighbor_builds: int
    h5_path: str
    png_path: str | None
    validation: dict | None
    stopped: str | None = None

    def lines(self) -> list[str]:
        out = [f"scene {self.scene}: {self.n_particles} particles ({self.n_fluid} fluid), {self.n_steps} steps "
               f"to t = {self.t_end:.4g}",
               f"wall time {self.wall_time:.1f} s (time stepping {self.compute_time:.1f} s), "
               f"{self.particle_steps_per_s / 1e6:.3f} M particle-steps/s, {self.n_neighbor_builds} neighbour builds, "
               f"{self.n_reallocations} reallocations",
               f"results: {self.h5_path}" + (f", picture: {self.png_path}" if self.png_path else "")]
        if self.validation:
            out.append("validation: " + ", ".join(f"{k} = {_fmt(v)}" for k, v in self.validation.items()
                                                 if isinstance(v, (int, float))))
        if self.stopped:
            out.append(f"STOPPED: {self.stopped}")
        return out


def _fmt(v):
    return f"{v:.4g}" if isinstance(v, float) else str(v)


def simulate(scene, out: str = "results", *, t_end: float | None = None, n_frames: int = 50,
             progress: bool = True, png: bool = True, raise_on_blowup: bool = False,
             resume: bool = False) -> RunSummary:
    """Run ``scene`` to ``t_end``, writing ``out/<scene>.h5`` (+ PNG); returns a RunSummary.

    Every frame is a full restart state: ``resume=True`` continues from the last frame of an
    existing ``out/<scene>.h5`` (e.g. after a crash or a blow-up: the last good state), appending
    frames to the same file.
    """
    t_end = float(scene.t_end if t_end is None else t_end)
    if not (t_end > 0 and math.isfinite(t_end)):
        raise ValueError(f"t_end: must be > 0, got {t_end}")
    os.makedirs(out, exist_ok=True)
    if not os.access(out, os.W_OK):
        raise ValueError(f"out: directory {out!r} is not writable")
    h5_path = os.path.join(out, f"{scene.name}.h5")
    p0 = scene.particles
    _check_finite(p0)
    n_total = max(1, int(math.ceil(t_end / scene.dt - 1e-9)))
    n_frames = max(1, min(n_frames, n_total))
    chunk = int(math.ceil(n_total / n_frames))
    n_total = chunk * n_frames  # equal chunks: one compilation (t_end is rounded up to a whole chunk)
    search, scheme, params, dt = scene.search, scene.scheme, scene.params, scene.dt

    t_wall0 = _time.perf_counter()
    t_start = 0.0
    if resume:
        from ..io.hdf5 import last_good_state

        if not os.path.exists(h5_path):
            raise ValueError(f"resume: no previous run at {h5_path!r}")
        p0, t_start = last_good_state(h5_path, p0)
        n_done = int(round(t_start / dt))  # count steps, not (float32) time
        remaining = max(0, int(math.ceil(t_end / dt - 1e-9)) - n_done)
        n_total = chunk * int(math.ceil(remaining / chunk))  # same frame spacing as the original run
    h0 = scheme.smoothing_length(p0, params)
    nbrs = search.allocate(p0.position, h0)
    n_realloc = 0
    while int(nbrs.overflow):  # never evaluate the initial state with a truncated list
        nbrs = search.reallocate(p0.position, h0, nbrs)
        n_realloc += 1
    state = init_state(scheme, search, dt, p0, nbrs, params, t_start)
    writer = FrameWriter(h5_path, scene, resume=resume)
    if not resume:
        writer.write(state.particles, float(state.time), scene.diagnostics)
    bar = _progress(progress, t_end)
    n_builds, steps_done, compute = 0, 0, 0.0
    stopped = None
    try:
        while steps_done < n_total:
            n = min(chunk, n_total - steps_done)
            start = state
            while True:
                t0 = _time.perf_counter()
                new, infos = run_chunk(scheme, search, dt, start, params, n)
                overflow = int(new.nbrs.overflow)
                compute += _time.perf_counter() - t0
                if overflow == 0 or _blew_up_first(infos):
                    break
                n_realloc += 1
                nb = search.reallocate(start.particles.position, start.particles.h,
                                       eqx.tree_at(lambda s: s.overflow, start.nbrs, new.nbrs.overflow))
                start = eqx.tree_at(lambda s: s.nbrs, start, nb)
                if bar is not None:
                    bar.write(f"neighbour capacity overflow ({describe_overflow(overflow)}): reallocated "
                              f"to K={nb.max_neighbors}, {nb.capacity}; rerunning chunk")
            bad = np.asarray(infos.bad)
            if bad.any():
                k = int(np.argmax(bad != 0))
                msg = (f"blow-up at step {steps_done + k + 1} (t = {float(infos.time[k]):.6g}): "
                       f"{describe_bad(int(bad[k]))}, {int(infos.n_bad[k])} particles affected; "
                       f"frames up to t = {float(start.time):.6g} are in {h5_path}")
                stopped = msg
                if raise_on_blowup:
                    raise SimulationError(msg)
                break
            n_builds += int(np.sum(np.asarray(infos.rebuilt)))
            state = new
            steps_done += n
            writer.write(state.particles, float(state.time), scene.diagnostics)
            if bar is not None:
                bar.update(float(state.time) - bar.n)
    finally:
        writer.close()
        if bar is not None:
            bar.close()
    png_path = None
    if png:
        from ..io.plot import snapshot

        png_path = os.path.join(out, f"{scene.name}.png")
        snapshot(h5_path, png_path, title=scene.name)
    validation = scene.validate(h5_path) if stopped is None else None
    if validation is not None:
        validation = {k: v for k, v in validation.items()}
        writer.write_validation(h5_path, validation)
    wall = _time.perf_counter() - t_wall0
    return RunSummary(scene.name, p0.n, scene.scheme.n_fluid, steps_done, float(state.time), wall, compute,
                      p0.n * steps_done / max(compute, 1e-9), n_realloc, n_builds, h5_path, png_path,
                      validation, stopped)


def _blew_up_first(infos) -> bool:
    """A blow-up flagged before (or without) the first neighbour overflow: report it, do not reallocate."""
    bad = np.asarray(infos.bad) != 0
    ovf = np.asarray(infos.overflow) != 0
    return bool(bad.any()) and (not ovf.any() or int(np.argmax(bad)) <= int(np.argmax(ovf)))


def _check_finite(p):
    for name in ("position", "velocity", "density", "mass", "h"):
        a = np.asarray(getattr(p, name))
        if not np.all(np.isfinite(a)):
            raise ValueError(f"initial state: {name} contains {int(np.sum(~np.isfinite(a)))} NaN/inf values")


def _progress(enabled: bool, t_end: float):
    if not enabled:
        return None
    from tqdm.auto import tqdm

    return tqdm(total=t_end, unit="s(sim)", bar_format="{l_bar}{bar}| t={n:.4g}/{total:.4g} [{elapsed}<{remaining}]")
