"""Light run loop shared by the variable-h experiments (stability_map.py, cost_accuracy.py).

Same mechanics as ``jsph.driver.simulate`` (jitted scan chunks, neighbour reallocation and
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

import _timing_env  # noqa: F401,I001  (first: no persistent compilation cache in timed runs)

import math
import time

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from jsph.driver.chunk import init_run, run_chunk
from jsph.run.flags import describe_bad


def run(scene, t_end: float, n_chunks: int, callback=None, warmup: bool = True) -> dict:
    """Run ``scene`` to ``t_end`` in ``n_chunks`` chunks ending at t_end k / n_chunks (the driver's loop).

    callback(state) -> dict of scalars, called on the initial state and after every chunk.
    Returns dict(times, diags (list of dicts), stopped (str or None), t_stop, step_time, cpu_time,
    raw_time, n_steps, n_recompiles, infos (concatenated per-step kinetic energy, time)).
    """
    search, scheme, params, dt = scene.search, scene.scheme, scene.params, scene.dt
    stepper, motions = scene.stepper, tuple(scene.motions)
    chunk = max(1, int(math.ceil(t_end / n_chunks / dt - 1e-9)) + 1)
    state, _ = init_run(scene)

    def call(s, t):
        return run_chunk(scheme, search, stepper, motions, s, params, chunk, jnp.asarray(t, s.time.dtype))

    if warmup:
        jax.block_until_ready(call(state, t_end / n_chunks))
    diags = [callback(state) if callback else {}]
    times = [float(state.time)]
    chunk_times, chunk_cpu, recompiled = [], [], []
    ke, tt = [], []
    stopped, t_stop, n_re, n_steps = None, None, 0, 0
    for k in range(1, n_chunks + 1):
        t_k = np.dtype(state.time.dtype).type(t_end * k / n_chunks)
        while state.time < t_k and stopped is None:
            start, fresh = state, False
            while True:
                t0, c0 = time.perf_counter(), time.process_time()
                new, infos = call(start, t_k)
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
            active = np.asarray(infos.active)
            bad = np.asarray(infos.bad)
            if bad.any():
                i = int(np.argmax(bad != 0))
                t_stop = float(infos.time[i])
                stopped = f"blow-up at t = {t_stop:.5g}: {describe_bad(int(bad[i]))}, {int(infos.n_bad[i])} particles"
                ke.append(np.asarray(infos.kinetic_energy)[:i])
                tt.append(np.asarray(infos.time)[:i])
                break
            ke.append(np.asarray(infos.kinetic_energy)[active])
            tt.append(np.asarray(infos.time)[active])
            n_steps += int(active.sum())
            state = new
        if stopped is not None:
            break
        times.append(float(state.time))
        diags.append(callback(state) if callback else {})
    rc = np.asarray(recompiled)

    def total(t):
        t = np.asarray(t)
        med = float(np.median(t[~rc])) if (~rc).any() else float(np.median(t))
        return float(np.where(rc, med, t).sum())

    return dict(times=np.asarray(times), diags=diags, stopped=stopped, t_stop=t_stop, step_time=total(chunk_times),
                cpu_time=total(chunk_cpu), raw_time=float(np.sum(chunk_times)), n_steps=n_steps,
                n_recompiles=n_re, state=state,
                kinetic_energy=np.concatenate(ke) if ke else np.zeros(0),
                step_times=np.concatenate(tt) if tt else np.zeros(0))
