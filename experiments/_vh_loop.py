"""Light run loop shared by the variable-h experiments (stability_map.py, cost_accuracy.py).

Same mechanics as ``jsph.run.driver.simulate`` (jitted scan chunks, neighbour reallocation and
chunk rerun on overflow, stop at the first blow-up flag) but with no HDF5 or PNG, a per-chunk
host callback for diagnostics, and timing that separates compilation from time stepping:

* one warm-up chunk is run (and discarded) before the clock starts, so ``step_time`` is the
  steady cost of time stepping (what changes with the particle count);
* chunks that recompiled after a reallocation are counted (``n_recompiles``) and replaced by
  the median chunk time in ``step_time`` (their raw time is in ``raw_time``);
* the process CPU time of every chunk is measured alongside (``cpu_time``, same recompile rule):
  on a machine shared with other jobs it is the better estimate of the time the run would take
  alone, since it does not count the time slices the other jobs get.
"""

from __future__ import annotations

import math
import time

import equinox as eqx
import jax
import numpy as np

from jsph.run.chunk import init_state, run_chunk
from jsph.run.errors import describe_bad


def run(scene, t_end: float, n_chunks: int, callback=None, warmup: bool = True) -> dict:
    """Run ``scene`` to ``t_end`` in ``n_chunks`` equal scan chunks.

    callback(state) -> dict of scalars, called on the initial state and after every chunk.
    Returns dict(times, diags (list of dicts), stopped (str or None), t_stop, step_time, cpu_time,
    raw_time, n_steps, n_recompiles, infos (concatenated per-step kinetic energy, time)).
    """
    search, scheme, params, dt = scene.search, scene.scheme, scene.params, scene.dt
    n_total = max(1, int(math.ceil(t_end / dt - 1e-9)))
    chunk = max(1, int(math.ceil(n_total / n_chunks)))
    n_chunks = int(math.ceil(n_total / chunk))
    p0 = scene.particles
    nbrs = search.allocate(p0.position, scheme.smoothing_length(p0, params))
    state = init_state(scheme, search, dt, p0, nbrs, params)
    if warmup:
        jax.block_until_ready(run_chunk(scheme, search, dt, state, params, chunk))
    diags = [callback(state) if callback else {}]
    times = [float(state.time)]
    chunk_times, chunk_cpu, recompiled = [], [], []
    ke, tt = [], []
    stopped, t_stop, n_re = None, None, 0
    for _ in range(n_chunks):
        start = state
        fresh = False
        while True:
            t0, c0 = time.perf_counter(), time.process_time()
            new, infos = run_chunk(scheme, search, dt, start, params, chunk)
            overflow = int(new.nbrs.overflow)  # blocks
            dt_wall, dt_cpu = time.perf_counter() - t0, time.process_time() - c0
            if overflow == 0:
                break
            n_re += 1
            fresh = True
            nb = search.reallocate(start.particles.position, start.particles.h,
                                   eqx.tree_at(lambda s: s.overflow, start.nbrs, new.nbrs.overflow))
            start = eqx.tree_at(lambda s: s.nbrs, start, nb)
        chunk_times.append(dt_wall)
        chunk_cpu.append(dt_cpu)
        recompiled.append(fresh)
        bad = np.asarray(infos.bad)
        if bad.any():
            k = int(np.argmax(bad != 0))
            t_stop = float(infos.time[k])
            stopped = f"blow-up at t = {t_stop:.5g}: {describe_bad(int(bad[k]))}, {int(infos.n_bad[k])} particles"
            ke.append(np.asarray(infos.kinetic_energy)[:k])
            tt.append(np.asarray(infos.time)[:k])
            break
        ke.append(np.asarray(infos.kinetic_energy))
        tt.append(np.asarray(infos.time))
        state = new
        times.append(float(state.time))
        diags.append(callback(state) if callback else {})
    rc = np.asarray(recompiled)

    def total(t):
        t = np.asarray(t)
        med = float(np.median(t[~rc])) if (~rc).any() else float(np.median(t))
        return float(np.where(rc, med, t).sum())

    return dict(times=np.asarray(times), diags=diags, stopped=stopped, t_stop=t_stop, step_time=total(chunk_times),
                cpu_time=total(chunk_cpu), raw_time=float(np.sum(chunk_times)), n_steps=int(len(rc) * chunk),
                n_recompiles=n_re, state=state,
                kinetic_energy=np.concatenate(ke) if ke else np.zeros(0),
                step_times=np.concatenate(tt) if tt else np.zeros(0))
