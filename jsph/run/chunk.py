"""Jitted ``lax.scan`` chunks of time steps (the only place the step function is compiled)."""

from __future__ import annotations

import equinox as eqx
import jax

from ..integrator import SimState, kick_drift_kick


def scan_steps(step, state: SimState, params, n_steps: int, *, checkpoint_every: int | None = None):
    """Run ``n_steps`` steps with ``lax.scan``; returns (state, stacked StepInfo).

    With ``checkpoint_every = k`` the loop is a scan of n/k outer steps, each a
    ``jax.checkpoint``-ed scan of k inner steps, so reverse-mode memory grows with n/k + k
    instead of n (the rollout's states at outer boundaries are stored, inner ones recomputed).
    ``n_steps`` must be a multiple of k.
    """
    if not checkpoint_every or checkpoint_every >= n_steps:
        return jax.lax.scan(lambda s, _: step(s, params), state, None, length=n_steps)
    k = int(checkpoint_every)
    if n_steps % k:
        raise ValueError(f"checkpoint_every: must divide n_steps={n_steps}, got {k}")

    @jax.checkpoint
    def inner(s):
        return jax.lax.scan(lambda s_, _: step(s_, params), s, None, length=k)

    state, infos = jax.lax.scan(lambda s, _: inner(s), state, None, length=n_steps // k)
    infos = jax.tree_util.tree_map(lambda a: a.reshape((n_steps,) + a.shape[2:]), infos)
    return state, infos


@eqx.filter_jit
def run_chunk(scheme, search, dt: float, state: SimState, params, n_steps: int):
    """Jitted: ``n_steps`` KDK steps from ``state``. Recompiles only when a static part changes
    (scheme, capacities, n_steps)."""
    _, step = kick_drift_kick(scheme, search, dt)
    return scan_steps(step, state, params, n_steps)


@eqx.filter_jit
def init_state(scheme, search, dt: float, particles, nbrs, params, time=0.0) -> SimState:
    init, _ = kick_drift_kick(scheme, search, dt)
    return init(particles, nbrs, params, time)
