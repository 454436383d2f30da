"""The driver's jitted pieces: the initial state and one chunk of steps (compiled once per static part)."""

from __future__ import annotations

import equinox as eqx

from ..checks import ValidationError
from ..integrator import kick_drift_kick
from ..memory import check_list_memory
from ..run.core import run_steps
from ..run.rollout import start_state


@eqx.filter_jit
def run_chunk(scheme, search, time_step, motions, state, params, n_steps: int, t_stop):
    """``n_steps`` KDK steps from ``state``, steps past ``t_stop`` skipped; (state, StepInfo [n_steps])."""
    _, step = kick_drift_kick(scheme, search, time_step, motions)
    state, _, infos = run_steps(step, state, params, n_steps, t_stop=t_stop)
    return state, infos


_start = eqx.filter_jit(start_state)


def init_run(scene):
    """(initial SimState, reallocations): the list allocated on the host (grown until the initial state
    fits: never evaluate with a truncated list), then the one initialisation path of every run."""
    p0, params, search, scheme = scene.particles, scene.params, scene.search, scene.scheme
    h0 = scheme.smoothing_length(p0, params)
    if not scene.neighbor_slack >= 1.0:  # also NaN
        raise ValidationError(f"neighbor_slack: must be >= 1, got {scene.neighbor_slack!r} (scene {scene.name!r})")
    nbrs = search.allocate(p0.position, h0, slack=scene.neighbor_slack)
    n_realloc = 0
    while int(nbrs.overflow):
        nbrs = search.reallocate(p0.position, h0, nbrs)
        n_realloc += 1
    check_list_memory(scene, nbrs, f"running {scene.name}")
    state = _start(scheme, search, scene.stepper, tuple(scene.motions), p0, nbrs, params)
    return state, n_realloc
