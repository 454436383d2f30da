"""The driver's jitted pieces: the initial state and one chunk of steps (compiled once per static part)."""

from __future__ import annotations

import functools

import equinox as eqx

from ..checks import ValidationError
from ..integrator import kick_drift_kick
from ..memory import check_list_memory
from ..run.core import run_steps
from ..run.rollout import start_state
from ..xla_options import with_defaults


@functools.cache
def _jit(fun):
    """``eqx.filter_jit(fun)`` with jsph's XLA options (``jsph/xla_options.py``), built at the first call."""
    return eqx.filter_jit(fun, compiler_options=with_defaults())


def _chunk(scheme, search, time_step, motions, state, params, n_steps: int, t_stop):
    _, step = kick_drift_kick(scheme, search, time_step, motions)
    state, _, infos = run_steps(step, state, params, n_steps, t_stop=t_stop)
    return state, infos


def run_chunk(scheme, search, time_step, motions, state, params, n_steps: int, t_stop):
    """``n_steps`` KDK steps from ``state``, steps past ``t_stop`` skipped; (state, StepInfo [n_steps])
    (jitted; the scheme, search, stepper, motions and ``n_steps`` are static)."""
    return _jit(_chunk)(scheme, search, time_step, motions, state, params, n_steps, t_stop)


def lower_chunk(scheme, search, time_step, motions, state, params, n_steps: int, t_stop):
    """``run_chunk`` lowered ahead of time, as compiled by it (``.compile()`` the result: benchmarks time
    XLA's compile apart from the run)."""
    return _jit(_chunk).lower(scheme, search, time_step, motions, state, params, n_steps, t_stop)


def _start(scheme, search, time_step, motions, particles, nbrs, params):
    return _jit(start_state)(scheme, search, time_step, motions, particles, nbrs, params)


#: ``Scene.neighbor_tiers = "auto"``: two tiers for runs of at least this many particle-steps. The second tier
#: makes each step ~1.25x faster but the run's programs compile ~3 s longer (its pair terms are traced twice):
#: the default dam break (2,093 particles x 3,979 steps = 8e6) took 13.2-13.3 CPU s with one tier and
#: 14.8-15.4 s with two; the a/80 one (15,458 x 12,715 = 2e8) 105 s and 89 s. Break-even ~3e7.
TIERS_MIN_PARTICLE_STEPS = 5e7


def resolve_tiers(scene, t_end: float | None = None) -> int:
    """``scene.neighbor_tiers`` (1, 2 or "auto": by the run's particle-steps, particles x (t_end / dt))."""
    tiers = scene.neighbor_tiers
    if tiers == "auto":
        steps = (scene.t_end if t_end is None else float(t_end)) / scene.dt
        return 2 if scene.particles.n * steps >= TIERS_MIN_PARTICLE_STEPS else 1
    if tiers not in (1, 2):
        raise ValidationError(f"neighbor_tiers: must be 1, 2 or 'auto', got {tiers!r} (scene {scene.name!r})")
    return tiers


def init_run(scene, t_end: float | None = None):
    """(initial SimState, reallocations): the list allocated on the host (grown until the initial state
    fits: never evaluate with a truncated list), then the one initialisation path of every run.
    ``t_end``: the run's end (default the scene's), for ``neighbor_tiers="auto"``."""
    p0, params, search, scheme = scene.particles, scene.params, scene.search, scene.scheme
    h0 = scheme.smoothing_length(p0, params)
    if not scene.neighbor_slack >= 1.0:  # also NaN
        raise ValidationError(f"neighbor_slack: must be >= 1, got {scene.neighbor_slack!r} (scene {scene.name!r})")
    tiers = resolve_tiers(scene, t_end)
    # capacities only (no stage 2 on the host): the start state rebuilds the list at once
    nbrs = search.allocate(p0.position, h0, slack=scene.neighbor_slack, tiers=tiers, built=False)
    n_realloc = 0
    while int(nbrs.overflow):
        nbrs = search.reallocate(p0.position, h0, nbrs)
        n_realloc += 1
    check_list_memory(scene, nbrs, f"running {scene.name}")
    state = _start(scheme, search, scene.stepper, tuple(scene.motions), p0, nbrs, params)
    while int(state.nbrs.overflow):  # host-sized capacities the start's own build outgrew: measure, rebuild
        nbrs = search.reallocate(p0.position, h0, eqx.tree_at(lambda nb: nb.overflow, nbrs, state.nbrs.overflow))
        n_realloc += 1
        check_list_memory(scene, nbrs, f"running {scene.name}")
        state = _start(scheme, search, scene.stepper, tuple(scene.motions), p0, nbrs, params)
    return state, n_realloc
