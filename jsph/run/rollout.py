"""Pure, jittable, differentiable rollouts: ``rollout(scene, params, n_steps) -> Rollout``.

    fn = make_rollout(scene, n_steps, checkpoint_every=10, save_every=20)   # host: allocate lists
    out = fn(params)                        # pure: jit / grad / vmap it
    out = fn(params, particles)             # ... or from a modified initial state
    out = rollout(scene, params, n_steps)   # convenience: the same, raising on bad flags when not traced

What is differentiable: every floating leaf of ``params`` (h_ratio, alpha, c0 [M], ...) and of the
initial ``Particles``. The smoothing length is recomputed from ``params.h_ratio`` inside every step,
so d/d h_ratio flows through the kernel, the pair terms and the viscosities. The time step is the
scene's control (``Scene.stepper``): adaptive by default, with the gradient flowing through the dt
choice (``integrator/timestep.py``), or fixed (``--set time_step=fixed``: dt independent of params).

Neighbour lists. Capacities (K neighbours per particle, the cell grid) are static shapes sized on
the host before tracing. With concrete params the list is sized for those params (any h_ratio just
works); under a transformation it is sized for ``capacity_h_ratio`` (default: the scene's h_ratio)
and the count slack ``neighbor_slack``. Inside the trace the list is built from the initial positions
and rebuilt in the scan when the Verlet skin is used up. Indices carry no gradient; the kernel and
its gradient vanish continuously at the support radius. A capacity that is too small is never
truncated silently: it sets ``Rollout.overflow``.

Errors as data. Under ``jit``/``grad``/``vmap`` nothing is raised: ``Rollout.overflow``,
``Rollout.bad`` and ``Rollout.first_bad_step`` are returned; the convenience ``rollout`` called with
concrete inputs checks them on the host (``run/flags.py``) and raises ``RolloutError``.

Memory. ``checkpoint_every="auto"`` (the default) checkpoints segments of ~sqrt(n) steps and
rematerialises every step (``run.core.auto_schedule``): the reverse pass holds O(sqrt(n)) states and one
step's residuals. None stores every step's residuals (GBs for 1000 steps of a few thousand particles);
an int k or a tuple of nested segment lengths and ``remat_step`` choose by hand (``run/core.py``). See
docs/gradients.md for the measured time and memory.
"""

from __future__ import annotations

import dataclasses
import functools
import math

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from ..compile_cache import enable_compile_cache
from ..integrator import AbstractTimeStep, SimState, StepInfo, kick_drift_kick
from ..neighbors import NeighborList
from ..params import Params
from ..state import Particles
from ..xla_options import with_defaults
from .core import AUTO, resolve_schedule, run_steps
from .flags import RolloutError, rollout_error


class Frame(eqx.Module):
    """One output frame: position [N, d], velocity [N, d], density [N], pressure [N], mass [N], h [N],
    material [N] int32, kind [N] int32, time []. Stacked frames have a leading [F] axis."""

    position: jnp.ndarray
    velocity: jnp.ndarray
    density: jnp.ndarray
    pressure: jnp.ndarray
    mass: jnp.ndarray
    h: jnp.ndarray
    material: jnp.ndarray
    kind: jnp.ndarray
    time: jnp.ndarray

    @classmethod
    def of(cls, state: SimState) -> Frame:
        p = state.particles
        return cls(p.position, p.velocity, p.density, p.pressure, p.mass, p.h, p.material, p.kind, state.time)


class Rollout(eqx.Module):
    """final: Frame after ``n_steps``; frames: Frame stacked [F] at step 0, save_every, ... (None unless
    ``save_every``); info: StepInfo stacked [n_steps]; overflow / bad: int32 OR of the neighbour-overflow
    and blow-up bits; first_bad_step: 1-based step of the first blow-up flag (0 if none)."""

    final: Frame
    frames: Frame | None
    info: StepInfo
    overflow: jnp.ndarray
    bad: jnp.ndarray
    first_bad_step: jnp.ndarray

    @property
    def ok(self):
        """Scalar bool (traceable): no overflow and no blow-up."""
        return (self.overflow == 0) & (self.bad == 0)


class RolloutFn(eqx.Module):
    """A pure rollout of a fixed number of steps (built by ``make_rollout``).

    ``fn(params, particles=None) -> Rollout`` is jitted and may be nested in the caller's ``jit``,
    ``grad``, ``vmap``. Arrays (initial particles, neighbour-list template) are inputs; everything else is
    static. ``compiler_options`` (sorted (key, value) pairs) go to XLA when this call is the outermost jit.
    """

    scheme: eqx.Module
    search: eqx.Module
    time_step: AbstractTimeStep
    motions: tuple
    particles: Particles
    nbrs: NeighborList
    n_steps: int = eqx.field(static=True)
    checkpoint: tuple = eqx.field(static=True)
    save_every: int | None = eqx.field(static=True)
    remat_step: bool = eqx.field(static=True)
    capacity_h_ratio: float = eqx.field(static=True)
    compiler_options: tuple = eqx.field(static=True, default=())

    def __call__(self, params: Params, particles: Particles | None = None) -> Rollout:
        particles = self.particles if particles is None else particles
        # XLA options apply to the outermost jit only (nested in the caller's jit they are not allowed)
        options = None if under_trace(params, particles, self) else self.compiler_options
        return jitted(_rollout_impl, options)(self, params, particles)

    def with_search(self, search) -> RolloutFn:
        """The same rollout with another search object (e.g. the batch-synchronised rebuild)."""
        return dataclasses.replace(self, search=search)


def start_state(scheme, search, time_step, motions, particles, nbrs, params, time=0.0) -> SimState:
    """The initial state: h from params, the list built at the initial positions, one evaluation."""
    init, _ = kick_drift_kick(scheme, search, time_step, motions)
    h0 = scheme.smoothing_length(particles, params)
    nbrs = search.build(particles.position, h0, nbrs)
    nbrs = eqx.tree_at(lambda nb: nb.n_builds, nbrs, jnp.zeros_like(nbrs.n_builds))
    return init(particles, nbrs, params, time)


def _rollout_impl(fn: RolloutFn, params: Params, particles: Particles) -> Rollout:
    _, step = kick_drift_kick(fn.scheme, fn.search, fn.time_step, fn.motions)
    state = start_state(fn.scheme, fn.search, fn.time_step, fn.motions, particles, fn.nbrs, params)
    state, frames, info = run_steps(step, state, params, fn.n_steps, checkpoint=fn.checkpoint,
                                    remat_step=fn.remat_step, save_every=fn.save_every, frame=Frame.of)
    any_bad = info.bad != 0
    first_bad = jnp.where(jnp.any(any_bad), jnp.argmax(any_bad) + 1, 0).astype(jnp.int32)
    bad = jax.lax.reduce(info.bad, np.int32(0), jax.lax.bitwise_or, (0,))
    overflow = state.nbrs.overflow | jax.lax.reduce(info.overflow, np.int32(0), jax.lax.bitwise_or, (0,))
    return Rollout(Frame.of(state), frames, info, overflow.astype(jnp.int32), bad.astype(jnp.int32), first_bad)


@functools.cache
def jitted(fun, compiler_options: tuple | None = (), static_argnums: tuple = ()):
    """``jax.jit(fun)`` with XLA ``compiler_options`` (hashable (key, value) pairs), one per combination,
    over jsph's default options (``jsph/xla_options.py``); None: no options at all (a jit nested in the
    caller's, where JAX allows none). The persistent compilation cache is switched on first
    (``jsph/compile_cache.py``)."""
    enable_compile_cache()
    options = None if compiler_options is None else with_defaults(compiler_options)
    return jax.jit(fun, compiler_options=options, static_argnums=static_argnums)


def options_key(compiler_options: dict | None) -> tuple:
    """Hashable form of an XLA compiler-options dict, e.g. {"xla_backend_optimization_level": 0}."""
    return tuple(sorted((compiler_options or {}).items()))


def capacity_ratio(scene, params=None, capacity_h_ratio: float | None = None) -> float:
    """The h_ratio the neighbour capacity is sized for: the given one, else the largest of the scene's and
    the (concrete) params' h_ratio."""
    if capacity_h_ratio is not None:
        ratio = float(capacity_h_ratio)
        if not (ratio > 0 and math.isfinite(ratio)):
            raise ValueError(f"capacity_h_ratio: must be a finite number > 0, got {capacity_h_ratio!r}")
        return ratio
    ratio = float(np.max(np.asarray(scene.params.h_ratio)))
    if params is not None and not is_traced(params):
        ratio = max(ratio, float(np.max(np.asarray(params.h_ratio))))
    return ratio


def allocate_neighbors(scene, *, capacity_h_ratio: float | None = None, neighbor_slack: float = 1.5,
                       particles: Particles | None = None, neighbor_tiers: int = 2) -> NeighborList:
    """Host: a neighbour list for ``scene`` sized for smoothing lengths up to ``capacity_h_ratio``
    (default: the scene's h_ratio): h = capacity_h_ratio * spacing for FIXED h, the scene's h scaled
    otherwise, so every h_ratio up to that value fits without overflow on the initial state.
    neighbor_tiers: 2 (default) splits the list into two tiers where that saves pair work
    (``neighbors/_tiers.py``), 1 keeps one [N, K] matrix."""
    p = scene.particles if particles is None else particles
    ratio = capacity_ratio(scene, None, capacity_h_ratio)
    if not neighbor_slack >= 1.0:
        raise ValueError(f"neighbor_slack: must be >= 1, got {neighbor_slack!r}")
    if neighbor_tiers not in (1, 2):
        raise ValueError(f"neighbor_tiers: must be 1 or 2, got {neighbor_tiers!r}")
    with jax.ensure_compile_time_eval():  # host work even while the caller's jit is tracing
        params = eqx.tree_at(lambda q: q.h_ratio, scene.params, jnp.asarray(ratio, scene.params.h_ratio.dtype))
        h = scene.scheme.smoothing_length(p, params)
        return scene.search.allocate(p.position, h, slack=neighbor_slack, tiers=neighbor_tiers)


def make_rollout(scene, n_steps: int, *, checkpoint_every=AUTO, save_every: int | None = None,
                 remat_step: bool | None = None, capacity_h_ratio: float | None = None, neighbor_slack: float = 1.5,
                 nbrs: NeighborList | None = None, compiler_options: dict | None = None,
                 time_step: AbstractTimeStep | None = None, neighbor_tiers: int = 2) -> RolloutFn:
    """Host: the pure rollout of ``n_steps`` steps of ``scene`` (allocates the neighbour list here).

    checkpoint_every: "auto" (default: segments of ~sqrt(n) steps, every step rematerialised:
    ``run.core.auto_schedule``), None (store every step's residuals), k or (k1, k2, ...) (``run/core.py``);
    save_every: also return frames every ``save_every`` steps (and at step 0); remat_step: checkpoint each
    step too (None: True with "auto", else False); capacity_h_ratio /
    neighbor_slack / neighbor_tiers: see ``allocate_neighbors`` (or pass a ready ``nbrs``); compiler_options: XLA options of
    the jit (e.g. {"xla_backend_optimization_level": 0}: faster compiles for short test runs);
    time_step: override the scene's time-step control.
    """
    ks, save_every, remat_step = resolve_schedule(n_steps, checkpoint_every, save_every, remat_step)
    if nbrs is None:
        nbrs = allocate_neighbors(scene, capacity_h_ratio=capacity_h_ratio, neighbor_slack=neighbor_slack,
                                  neighbor_tiers=neighbor_tiers)
    return RolloutFn(scheme=scene.scheme, search=scene.search, time_step=time_step or scene.stepper,
                     motions=tuple(scene.motions), particles=scene.particles, nbrs=nbrs, n_steps=int(n_steps),
                     checkpoint=ks, save_every=save_every, remat_step=bool(remat_step),
                     capacity_h_ratio=capacity_ratio(scene, None, capacity_h_ratio),
                     compiler_options=options_key(compiler_options))


def is_traced(*trees) -> bool:
    """True if any leaf of ``trees`` is a JAX tracer (we are inside jit/grad/vmap)."""
    return any(isinstance(leaf, jax.core.Tracer) for t in trees for leaf in jax.tree_util.tree_leaves(t))


def under_trace(*trees) -> bool:
    """True inside any JAX trace (a caller's jit, scan body, grad), even when ``trees`` are concrete
    (e.g. a rollout of closed-over params inside the caller's jit): XLA options are then not allowed."""
    try:
        from jax._src.core import trace_state_clean
    except ImportError:  # a JAX without it: tracers in the arguments are the only sign
        return is_traced(*trees)
    return is_traced(*trees) or not trace_state_clean()


def rollout(scene, params: Params | None = None, n_steps: int | None = None, *, particles: Particles | None = None,
            checkpoint_every=AUTO, save_every: int | None = None, remat_step: bool | None = None,
            capacity_h_ratio: float | None = None, neighbor_slack: float = 1.5, raise_on_error: bool | None = None,
            compiler_options: dict | None = None, time_step: AbstractTimeStep | None = None,
            neighbor_tiers: int = 2) -> Rollout:
    """Run ``n_steps`` (default: the scene's t_end / dt) steps of ``scene`` with ``params``.

    Jittable and differentiable with respect to ``params`` and ``particles`` (a modified initial state,
    default ``scene.particles``). With concrete params the neighbour capacity is sized for them.
    ``raise_on_error`` (default: True unless called under a JAX transformation) raises ``RolloutError``
    when a flag is set.
    """
    from ..checks import check_rollout_args

    check_rollout_args(scene, params, n_steps, checkpoint_every=checkpoint_every, save_every=save_every,
                       params_type=Params)
    params = scene.params if params is None else params
    n_steps = scene.n_steps if n_steps is None else n_steps
    traced = is_traced(params, particles)
    if particles is not None and not traced:
        _check_particles(scene, particles)
    cap = capacity_ratio(scene, params, capacity_h_ratio)
    fn = make_rollout(scene, n_steps, checkpoint_every=checkpoint_every, save_every=save_every,
                      remat_step=remat_step, capacity_h_ratio=cap, neighbor_slack=neighbor_slack,
                      compiler_options=compiler_options, time_step=time_step, neighbor_tiers=neighbor_tiers)
    out = fn(params, particles)
    if raise_on_error is None:
        raise_on_error = not traced
    if raise_on_error:
        if traced:
            raise ValueError("raise_on_error=True needs concrete inputs; under jit/grad/vmap read Rollout.overflow "
                             "and Rollout.bad instead")
        check(out, fn)
    return out


def check(out: Rollout, fn: RolloutFn | None = None):
    """Host: raise ``RolloutError`` if ``out`` (concrete, unbatched) has an error flag set."""
    cap = f"h_ratio <= {fn.capacity_h_ratio:.4g}" if fn is not None else "the scene's h_ratio"
    msg = rollout_error(int(out.overflow), int(out.bad), out.info, cap)
    if msg:
        raise RolloutError(msg)


def _check_particles(scene, particles: Particles):
    ref = scene.particles
    if jax.tree_util.tree_structure(particles) != jax.tree_util.tree_structure(ref):
        raise ValueError("particles: expected a jsph.Particles like scene.particles")
    for name in ("position", "velocity", "density", "mass", "spacing"):
        a, b = getattr(particles, name), getattr(ref, name)
        if a.shape != b.shape:
            raise ValueError(f"particles.{name}: expected shape {b.shape} (the scene's), got {a.shape}")
        if not bool(jnp.all(jnp.isfinite(a))):
            raise ValueError(f"particles.{name}: contains NaN or inf")


__all__ = ["Frame", "Rollout", "RolloutError", "RolloutFn", "allocate_neighbors", "capacity_ratio", "check",
           "is_traced", "make_rollout", "rollout", "start_state"]
