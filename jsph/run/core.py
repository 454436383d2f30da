"""The one run core: ``n_steps`` steps of a step function as (nested, checkpointed) ``lax.scan``s.

    state, frames, infos = run_steps(step, state, params, n_steps, checkpoint=(10,), save_every=20,
                                     frame=Frame.of, t_stop=None)

Used by ``rollout`` (pure, differentiable), ``run_batch`` (vmapped) and the host driver (chunks of a
run between output frames). Pure and jittable; no I/O.

checkpoint = (k1, k2, ...) (or "auto", chosen from the length by ``resolve_schedule``): level 1 is a
``jax.checkpoint``-ed scan of k1 steps, level 2 a checkpointed scan of k2 level-1 segments, ... so
reverse-mode memory grows with n/(k1 k2 ..) + k1 + k2 + ... instead of n (diffrax's
RecursiveCheckpointAdjoint in spirit); () stores every step.
remat_step also checkpoints every single step. save_every = s: also return ``frame(state)`` at step 0
and after every s steps (stacked [n/s + 1]). t_stop: steps taken once the state's time has reached
t_stop are skipped (``lax.cond``; ``StepInfo.active`` False), and the step that reaches it is
shortened to end exactly there (the driver's frames land on their output times).
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

from ..integrator import StepInfo


#: ``checkpoint_every="auto"``: segments from the rollout length (``auto_schedule``)
AUTO = "auto"
#: spans up to this length get one checkpoint level; longer ones two
ONE_LEVEL_MAX = 4096


def _divisor_near(n: int, target: float) -> int:
    """The divisor of n nearest to ``target`` (ties: the smaller); 1 if n has none in [2, n)."""
    divs = [d for d in range(2, n) if n % d == 0]
    return min(divs, key=lambda d: (abs(d - target), d)) if divs else 1


def auto_schedule(n_steps: int, save_every: int | None = None) -> tuple[tuple, bool]:
    """The checkpoint schedule of ``checkpoint_every="auto"``: (segment lengths, remat_step).

    Every step is rematerialised (``remat_step``: a step's residuals live only while its own backward
    runs) and the span (``save_every`` or ``n_steps``) is split into segments of k ~ sqrt(span) steps
    (span <= ONE_LEVEL_MAX) or two levels k1 ~ k2 ~ span^(1/3) (longer spans), k dividing the span: the
    reverse pass then holds O(sqrt(span)) (O(span^(1/3))) states plus ONE step's residuals and recomputes
    each step about twice (three times with two levels). Measured (``experiments/bench_gradients.py``,
    docs/gradients.md): TGV 2,500 particles, 1000 steps: ``(25,) + remat`` 5.9x the forward time (the
    fastest of the five schedules timed) at 1.04x its peak RSS; the un-checkpointed scan would need 30 GB.
    A span with no divisor near its root (a prime) gets remat only (one state per step)."""
    span = int(save_every or n_steps)
    if span < 8:
        return (), True
    if span <= ONE_LEVEL_MAX:
        k = _divisor_near(span, span ** 0.5)
        return ((k,) if k > 1 else ()), True
    k1 = _divisor_near(span, span ** (1 / 3))
    if k1 == 1:
        return (), True
    k2 = _divisor_near(span // k1, (span // k1) ** 0.5)
    return ((k1, k2) if k2 > 1 else (k1,)), True


def resolve_schedule(n_steps, checkpoint=AUTO, save_every=None, remat_step=None) -> tuple[tuple, int | None, bool]:
    """(segment lengths, save_every, remat_step) of a rollout: ``checkpoint="auto"`` takes
    ``auto_schedule``; remat_step None means the schedule's choice (auto: True, explicit segments: False)."""
    remat_auto = False
    if isinstance(checkpoint, str):
        if checkpoint != AUTO:
            raise ValueError(f"checkpoint_every: must be 'auto', None, an integer >= 1 or a tuple of them, "
                             f"got {checkpoint!r}")
        _, save_every = loop_structure(n_steps, None, save_every)  # validated before the schedule reads it
        checkpoint, remat_auto = auto_schedule(n_steps, save_every)
    ks, save_every = loop_structure(n_steps, checkpoint, save_every)
    return ks, save_every, bool(remat_auto if remat_step is None else remat_step)


def loop_structure(n_steps, checkpoint=None, save_every=None) -> tuple[tuple, int | None]:
    """Validate the loop structure; returns (checkpoint segment lengths, save_every or None)."""
    if isinstance(n_steps, bool) or not isinstance(n_steps, (int, np.integer)) or n_steps < 1:
        raise ValueError(f"n_steps: must be an integer >= 1, got {n_steps!r}")
    if checkpoint is None or (isinstance(checkpoint, (int, np.integer)) and checkpoint == 0):
        ks = ()
    elif isinstance(checkpoint, (int, np.integer)):
        ks = (int(checkpoint),)
    else:
        ks = tuple(int(k) for k in checkpoint)
    if any(k < 1 for k in ks):
        raise ValueError(f"checkpoint_every: segment lengths must be >= 1, got {checkpoint!r}")
    if save_every is not None:
        if isinstance(save_every, bool) or not isinstance(save_every, (int, np.integer)):
            raise ValueError(f"save_every: must be an integer >= 1 dividing n_steps={n_steps}, got {save_every!r}")
        save_every = int(save_every)
        if save_every < 1 or n_steps % save_every:
            raise ValueError(f"save_every: must be >= 1 and divide n_steps={n_steps}, got {save_every}")
    span = save_every or n_steps
    prod = int(np.prod(ks)) if ks else 1
    if ks and span % prod:
        what = "save_every" if save_every else "n_steps"
        raise ValueError(f"checkpoint_every: the product of the segment lengths ({prod}) must divide "
                         f"{what}={span}")
    return ks, save_every


def _stack(infos, n: int):
    return jax.tree_util.tree_map(lambda a: a.reshape((n,) + a.shape[2:]), infos)


def _nested(unit, state, n: int, ks: tuple):
    """n applications of ``unit`` with the checkpoint levels ``ks`` (outermost last)."""
    def level(s, depth: int, length: int):
        if depth == 0:
            return jax.lax.scan(lambda c, _: unit(c), s, None, length=length)
        k = int(np.prod(ks[:depth]))
        inner = jax.checkpoint(lambda c: level(c, depth - 1, k))
        s, infos = jax.lax.scan(lambda c, _: inner(c), s, None, length=length // k)
        return s, _stack(infos, length)

    # a level whose segment is the whole run needs no checkpoint
    ks = tuple(k for i, k in enumerate(ks) if int(np.prod(ks[:i + 1])) < n) if ks else ()
    return level(state, len(ks), n)


def run_steps(step, state, params, n_steps: int, *, checkpoint=None, remat_step: bool = False,
              save_every: int | None = None, frame=None, t_stop=None):
    """(state, frames or None, StepInfo stacked [n_steps]) after ``n_steps`` applications of ``step``.

    ``step(state, params, t_stop) -> (state, info)`` on a ``SimState`` (a skipped step reports
    ``StepInfo.skipped``); ``frame(state)`` builds a saved frame.
    """
    ks, save_every = loop_structure(n_steps, checkpoint, save_every)

    def one(s):
        if t_stop is None:
            return step(s, params, None)
        stop = jnp.asarray(t_stop, s.time.dtype)
        return jax.lax.cond(s.time < stop, lambda c: step(c, params, stop), lambda c: (c, StepInfo.skipped(c)), s)

    unit = jax.checkpoint(one) if remat_step else one
    if save_every is None:
        state, infos = _nested(unit, state, n_steps, ks)
        return state, None, infos
    if frame is None:
        raise ValueError("save_every: needs a frame function")

    def segment(s, _):
        s, inf = _nested(unit, s, save_every, ks)
        return s, (frame(s), inf)

    first = frame(state)
    state, (frames, infos) = jax.lax.scan(segment, state, None, length=n_steps // save_every)
    frames = jax.tree_util.tree_map(lambda a0, a: jnp.concatenate([a0[None], a], 0), first, frames)
    return state, frames, _stack(infos, n_steps)
