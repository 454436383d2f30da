"""Pure, jittable, differentiable rollouts: ``rollout(scene, params, n_steps) -> Rollout``.

    fn = make_rollout(scene, n_steps, checkpoint_every=10, save_every=20)   # host: allocate lists
    out = fn(params)                        # pure: jit / grad / vmap it
    out = fn(params, particles)             # ... or from a modified initial state
    out = rollout(scene, params, n_steps)   # convenience: the same, raising on bad flags when not traced

What is differentiable: every floating leaf of ``params`` (h_ratio, alpha, c0 [M], ...) and of the
initial ``Particles`` (position, velocity, density, ...). The smoothing length is recomputed from
``params.h_ratio`` inside every step (``scheme.smoothing_length``), so d/d h_ratio flows through
the kernel, the pair terms and the viscosities. The time step ``dt`` is NOT a function of the
parameters: it is fixed when the scene is set up (``stable_dt`` with the scene's own h_ratio and
c0), so changing ``h_ratio`` or ``c0`` changes the CFL number, not dt.

Neighbour lists. The list capacities (K neighbours per particle, the cell grid) are static
shapes, so they are sized on the host before tracing (``make_rollout``), from the scene's
initial positions with the smoothing length of ``capacity_h_ratio`` (default: the scene's
h_ratio) and the count slack of ``neighbor_slack``. Inside the trace the list is built from the
actual initial positions and rebuilt in the scan whenever the Verlet skin is used up. Indices
carry no gradient; the kernel and its gradient vanish continuously at the support radius, so a
pair entering or leaving the list does not make the rollout discontinuous. A capacity that is too
small is never truncated silently: it sets ``Rollout.overflow`` (bits of ``neighbors.OVERFLOW_*``).

Errors as data. Under ``jit``/``grad``/``vmap`` nothing is raised: ``Rollout.overflow``,
``Rollout.bad`` (bits of ``integrator.BAD_*``: non-finite values, particles outside the box,
density out of band) and ``Rollout.first_bad_step`` are returned. The convenience ``rollout``
called with concrete (non-traced) inputs checks them on the host and raises ``RolloutError``.

Memory. Reverse mode stores the residuals of every step unless told otherwise:
``checkpoint_every = k`` runs n/k outer steps each a ``jax.checkpoint``-ed scan of k steps
(``run.chunk.scan_steps``); a tuple ``(k1, k2, ...)`` nests the checkpoints recursively (inner
segments of k1 steps, grouped by k2, ...), and ``remat_step=True`` also checkpoints every single
step (stores only the carried state per step). See docs/gradients.md for the measured memory.
"""

from __future__ import annotations

import collections
import dataclasses
import functools
import math

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from .integrator import BAD_NAMES, SimState, StepInfo, kick_drift_kick
from .neighbors import NeighborList, describe_overflow
from .params import Params
from .run.chunk import scan_steps
from .run.errors import SimulationError
from .state import Particles

#: how often the rollout body has been traced, per kind ("rollout"); tests use it to assert no retracing
TRACE_COUNT: collections.Counter = collections.Counter()


class RolloutError(SimulationError):
    """A non-traced ``rollout`` ended with an error flag set (neighbour overflow or blow-up)."""


class Frame(eqx.Module):
    """One output frame with the fields of the HDF5 output (``io/hdf5.FIELDS``) plus time.

    position [N, d], velocity [N, d], density [N], pressure [N], mass [N], h [N],
    material [N] int32, kind [N] int32, time []. Stacked frames have a leading [F] axis.
    """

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
    """Result of a rollout.

    final: Frame after ``n_steps``; frames: Frame stacked [F] at t = 0, save_every dt, ... (None
    unless ``save_every``); info: StepInfo stacked [n_steps] (time, kinetic energy, max speed,
    flags per step); overflow: int32 OR of the neighbour-overflow bits; bad: int32 OR of the
    blow-up bits; first_bad_step: int32, 1-based step of the first blow-up flag (0 if none).
    """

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


def _segments(n_steps: int, checkpoint_every, save_every) -> tuple:
    """Validate the loop structure; returns (checkpoint lengths tuple, save_every or None)."""
    if not isinstance(n_steps, (int, np.integer)) or n_steps < 1:
        raise ValueError(f"n_steps: must be an integer >= 1, got {n_steps!r}")
    if checkpoint_every is None or checkpoint_every == 0:
        ks = ()
    elif isinstance(checkpoint_every, (int, np.integer)):
        ks = (int(checkpoint_every),)
    else:
        ks = tuple(int(k) for k in checkpoint_every)
    if any(k < 1 for k in ks):
        raise ValueError(f"checkpoint_every: segment lengths must be >= 1, got {checkpoint_every!r}")
    if save_every is not None:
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


def _nested(step, state, params, n: int, ks: tuple, remat_step: bool):
    """n steps as nested scans; level l is a ``jax.checkpoint``-ed scan of ks[l] inner units.

    ks = () : plain scan (or per-step checkpoint with remat_step);
    ks = (k,) and no remat_step: exactly ``run.chunk.scan_steps(checkpoint_every=k)``.
    """
    if len(ks) == 1 and not remat_step:
        return scan_steps(step, state, params, n, checkpoint_every=ks[0] if ks[0] < n else None)
    unit = jax.checkpoint(step) if remat_step else step

    def level(s, depth: int, length: int):
        """Run ``length`` steps from s using the segment lengths ks[:depth]."""
        if depth == 0:
            return jax.lax.scan(lambda c, _: unit(c, params), s, None, length=length)
        k = int(np.prod(ks[:depth]))
        inner = jax.checkpoint(lambda c: level(c, depth - 1, k))
        s, infos = jax.lax.scan(lambda c, _: inner(c), s, None, length=length // k)
        return s, jax.tree_util.tree_map(lambda a: a.reshape((length,) + a.shape[2:]), infos)

    return level(state, len(ks), n)


class RolloutFn(eqx.Module):
    """A pure rollout of a fixed number of steps (built by ``make_rollout``).

    ``fn(params, particles=None) -> Rollout`` is jitted and may be nested in the caller's ``jit``,
    ``grad``, ``vmap``. Array fields (the default initial particles and the neighbour-list template)
    are inputs; everything else is static (changing it recompiles). ``compiler_options`` (sorted
    (key, value) pairs) go to XLA when this call is the outermost jit.
    """

    scheme: eqx.Module
    search: eqx.Module
    particles: Particles
    nbrs: NeighborList
    dt: float = eqx.field(static=True)
    n_steps: int = eqx.field(static=True)
    checkpoint: tuple = eqx.field(static=True)
    save_every: int | None = eqx.field(static=True)
    remat_step: bool = eqx.field(static=True)
    capacity_h_ratio: float = eqx.field(static=True)
    compiler_options: tuple = eqx.field(static=True, default=())

    def __call__(self, params: Params, particles: Particles | None = None) -> Rollout:
        particles = self.particles if particles is None else particles
        # XLA options apply to the outermost jit only (nested in the caller's jit they are not allowed)
        options = () if is_traced(params, particles, self) else self.compiler_options
        return jitted(_rollout_impl, options)(self, params, particles)

    def with_search(self, search) -> RolloutFn:
        """The same rollout with another search object (e.g. the batch-synchronised rebuild)."""
        return dataclasses.replace(self, search=search)


def _rollout_impl(fn: RolloutFn, params: Params, particles: Particles) -> Rollout:
    TRACE_COUNT["rollout"] += 1
    scheme, search = fn.scheme, fn.search
    init, step = kick_drift_kick(scheme, search, fn.dt)
    h0 = scheme.smoothing_length(particles, params)
    nbrs = search.build(particles.position, h0, fn.nbrs)
    nbrs = eqx.tree_at(lambda nb: nb.n_builds, nbrs, jnp.zeros_like(nbrs.n_builds))
    state = init(particles, nbrs, params)
    if fn.save_every is None:
        state, info = _nested(step, state, params, fn.n_steps, fn.checkpoint, fn.remat_step)
        frames = None
    else:
        def segment(s, _):
            s, inf = _nested(step, s, params, fn.save_every, fn.checkpoint, fn.remat_step)
            return s, (Frame.of(s), inf)

        first = Frame.of(state)
        state, (frames, info) = jax.lax.scan(segment, state, None, length=fn.n_steps // fn.save_every)
        frames = jax.tree_util.tree_map(lambda a0, a: jnp.concatenate([a0[None], a], 0), first, frames)
        info = jax.tree_util.tree_map(lambda a: a.reshape((fn.n_steps,) + a.shape[2:]), info)
    any_bad = info.bad != 0
    first_bad = jnp.where(jnp.any(any_bad), jnp.argmax(any_bad) + 1, 0).astype(jnp.int32)
    bad = jax.lax.reduce(info.bad, np.int32(0), jax.lax.bitwise_or, (0,))
    overflow = state.nbrs.overflow | jax.lax.reduce(info.overflow, np.int32(0), jax.lax.bitwise_or, (0,))
    return Rollout(Frame.of(state), frames, info, overflow.astype(jnp.int32), bad.astype(jnp.int32), first_bad)


@functools.cache
def jitted(fun, compiler_options: tuple = (), static_argnums: tuple = ()):
    """``jax.jit(fun)`` with XLA ``compiler_options`` (hashable (key, value) pairs), one per combination."""
    return jax.jit(fun, compiler_options=dict(compiler_options) or None, static_argnums=static_argnums)


def options_key(compiler_options: dict | None) -> tuple:
    """Hashable form of an XLA compiler-options dict, e.g. {"xla_backend_optimization_level": 0}."""
    return tuple(sorted((compiler_options or {}).items()))


def allocate_neighbors(scene, *, capacity_h_ratio: float | None = None, neighbor_slack: float = 1.5,
                       particles: Particles | None = None) -> NeighborList:
    """Host: a neighbour list for ``scene`` sized for smoothing lengths up to ``capacity_h_ratio``.

    The list is allocated with h = capacity_h_ratio * spacing (fixed-h scenes; for other
    ``h_mode`` the scene's h scaled by capacity_h_ratio / h_ratio), so every h_ratio up to that
    value fits without overflow on the initial state.
    """
    p = scene.particles if particles is None else particles
    base = float(np.max(np.asarray(scene.params.h_ratio)))  # scalar or (fine, coarse)
    ratio = base if capacity_h_ratio is None else float(capacity_h_ratio)
    if not (ratio > 0 and math.isfinite(ratio)):
        raise ValueError(f"capacity_h_ratio: must be > 0, got {capacity_h_ratio!r}")
    if not neighbor_slack >= 1.0:
        raise ValueError(f"neighbor_slack: must be >= 1, got {neighbor_slack!r}")
    # host work even when called while the caller's jit is tracing (concrete scene arrays only)
    with jax.ensure_compile_time_eval():
        params = eqx.tree_at(lambda q: q.h_ratio, scene.params, jnp.asarray(ratio, scene.params.h_ratio.dtype))
        h = scene.scheme.smoothing_length(p, params)
        return scene.search.allocate(p.position, h, slack=neighbor_slack)


def make_rollout(scene, n_steps: int, *, checkpoint_every=None, save_every: int | None = None,
                 remat_step: bool = False, capacity_h_ratio: float | None = None,
                 neighbor_slack: float = 1.5, nbrs: NeighborList | None = None,
                 compiler_options: dict | None = None) -> RolloutFn:
    """Host: the pure rollout of ``n_steps`` steps of ``scene`` (allocates the neighbour list here).

    checkpoint_every: None (store every step for reverse mode), k (two-level: n/k checkpointed
    scans of k steps, the project's ``scan_steps``) or a tuple (k1, k2, ...) of nested segment
    lengths; the product must divide n_steps (or save_every). save_every: also return frames every
    ``save_every`` steps (and at t = 0). remat_step: checkpoint each step too. capacity_h_ratio /
    neighbor_slack: see ``allocate_neighbors``; or pass a ready ``nbrs``. compiler_options: XLA
    options of the jit (e.g. {"xla_backend_optimization_level": 0} compiles ~3x faster and runs
    slower: for short test runs).
    """
    ks, save_every = _segments(n_steps, checkpoint_every, save_every)
    if nbrs is None:
        nbrs = allocate_neighbors(scene, capacity_h_ratio=capacity_h_ratio, neighbor_slack=neighbor_slack)
    cap = float(np.max(np.asarray(scene.params.h_ratio))) if capacity_h_ratio is None else float(capacity_h_ratio)
    return RolloutFn(scheme=scene.scheme, search=scene.search, particles=scene.particles, nbrs=nbrs,
                     dt=float(scene.dt), n_steps=int(n_steps), checkpoint=ks, save_every=save_every,
                     remat_step=bool(remat_step), capacity_h_ratio=cap,
                     compiler_options=options_key(compiler_options))


_CACHE: dict = {}


def _cached_rollout(scene, n_steps, **kw) -> RolloutFn:
    """make_rollout, memoised on the scene object (held weakly through its id and a check)."""
    key = (id(scene), int(n_steps), tuple(sorted((k, _hashable(v)) for k, v in kw.items())))
    hit = _CACHE.get(key)
    if hit is not None and hit[0] is scene.particles and hit[1] is scene.search:
        return hit[2]
    kw = {**kw, "compiler_options": dict(kw.get("compiler_options") or ())}
    fn = make_rollout(scene, n_steps, **kw)
    if len(_CACHE) > 32:
        _CACHE.clear()
    _CACHE[key] = (scene.particles, scene.search, fn)
    return fn


def _hashable(v):
    return tuple(v) if isinstance(v, list) else v


def is_traced(*trees) -> bool:
    """True if any leaf of ``trees`` is a JAX tracer (we are inside jit/grad/vmap)."""
    return any(isinstance(leaf, jax.core.Tracer) for t in trees for leaf in jax.tree_util.tree_leaves(t))


def rollout(scene, params: Params | None = None, n_steps: int | None = None, *, particles: Particles | None = None,
            checkpoint_every=None, save_every: int | None = None, remat_step: bool = False,
            capacity_h_ratio: float | None = None, neighbor_slack: float = 1.5,
            raise_on_error: bool | None = None, compiler_options: dict | None = None) -> Rollout:
    """Run ``n_steps`` (default: the scene's t_end / dt) steps of ``scene`` with ``params``.

    Jittable and differentiable with respect to ``params`` and ``particles`` (a modified initial
    state, default ``scene.particles``). Returns a ``Rollout`` (final frame, optional frames,
    per-step info, error flags). ``raise_on_error`` (default: True unless called under a JAX
    transformation) raises ``RolloutError`` when a flag is set. The neighbour list is allocated on
    the host once per (scene, options) and cached.
    """
    params = scene.params if params is None else params
    n_steps = scene.n_steps if n_steps is None else n_steps
    traced = is_traced(params, particles)
    if particles is not None and not traced:
        _check_particles(scene, particles)
    fn = _cached_rollout(scene, n_steps, checkpoint_every=checkpoint_every, save_every=save_every,
                         remat_step=remat_step, capacity_h_ratio=capacity_h_ratio, neighbor_slack=neighbor_slack,
                         compiler_options=options_key(compiler_options))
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
    """Host: raise ``RolloutError`` if ``out`` (concrete, unbatched) has an error flag set.

    A blow-up at or before the first neighbour overflow is reported as the blow-up (the overflow is
    then its consequence: particles clumping); otherwise the overflow.
    """
    overflow, bad = int(out.overflow), int(out.bad)
    ovf_steps = np.flatnonzero(np.asarray(out.info.overflow) != 0)
    first_ovf = int(ovf_steps[0]) + 1 if ovf_steps.size else (0 if not overflow else 1)
    k = int(out.first_bad_step)
    if bad and (not overflow or k <= first_ovf):
        names = ", ".join(name for bitv, name in BAD_NAMES.items() if bad & bitv)
        t = float(out.info.time[k - 1]) if k > 0 else float("nan")
        extra = f" (then also a neighbour overflow: {describe_overflow(overflow)})" if overflow else ""
        raise RolloutError(f"blow-up at step {k} (t = {t:.6g}): {names}, {int(out.info.n_bad[k - 1])} particles "
                           f"affected{extra}")
    if overflow:
        cap = f"h_ratio <= {fn.capacity_h_ratio:.4g}" if fn is not None else "the scene's h_ratio"
        raise RolloutError(f"neighbour capacity overflow ({describe_overflow(overflow)}) at step {first_ovf}: the "
                           f"lists were allocated for {cap}; pass a larger capacity_h_ratio or neighbor_slack "
                           f"(nothing was truncated silently: this result is invalid)")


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


__all__ = [
    "TRACE_COUNT",
    "Frame",
    "Rollout",
    "RolloutError",
    "RolloutFn",
    "allocate_neighbors",
    "check",
    "is_traced",
    "make_rollout",
    "rollout",
]
