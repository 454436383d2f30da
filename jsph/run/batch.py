"""Many simulations in one jitted, vmapped computation: ``run_batch(scene, params_batch, n_steps)``.

    pb = sweep(scene.params, h_ratio=np.linspace(0.9, 2.0, 12))   # h_ratio [12], other leaves shared
    out = run_batch(scene, pb, 400, save_every=100)                # Rollout with a leading [12] axis

Which leaves are batched is read from the shapes: a leaf of ``params_batch`` (or of
``particles_batch``) with one more leading axis than the scene's leaf is batched, any other leaf is
shared by all members (``sweep`` and ``grid`` build such pytrees).

Neighbour lists. One static capacity serves the whole batch: it is allocated on the host for the
largest h_ratio in the batch (``capacity_h_ratio``). Inside ``vmap`` the Verlet-skin test is
synchronised over the batch (``SyncedRebuild``: a member rebuilds when any member needs it, via a
``psum`` over the vmapped axis), so the rebuild stays a real ``lax.cond`` instead of a ``select``
that would rebuild every member at every step. Rebuilding earlier than needed only adds pairs
outside the kernel support, which contribute exactly zero, so a batched member equals its
unbatched run up to the summation order (round-off).

Grouping. ``chunk=c`` runs groups of c vmapped members one after another (``lax.map``) inside the
jit; ``chunk=None`` vmaps the whole batch. The default ``"auto"`` is 1 on CPU (one member at a time:
its working set stays in cache, and a vmapped gather is slower there: 64 x 400-particle TGV members
run at 1.5x the rate of the full vmap, ``experiments/bench_small_batch.py``) and None on an
accelerator, where the full vmap is expected to fill the device (not measured here: no GPU was lent).

Sharding. ``mesh=True`` (or a ``jax.sharding.Mesh`` with one axis) splits the batch axis over the
devices (``shard_map``): each device runs its own members, grouped as above; shared leaves are
replicated. On CPU several devices come from ``XLA_FLAGS=--xla_force_host_platform_device_count=N``
(one thread each, so a batch uses every core). A batch that does not divide by the device count is
padded with copies of its last member (dropped from the result).
"""

from __future__ import annotations

import dataclasses
import functools
import itertools

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from ..params import Params
from ..state import Particles
from .flags import RolloutError, needs_reallocation
from .rollout import Rollout, RolloutFn, check, is_traced, jitted, make_rollout, options_key, under_trace

AXIS = "batch"  # the vmapped members
MESH_AXIS = "devices"  # mesh=True's one device axis (a name of its own: psum over AXIS stays per device)


class SyncedRebuild(eqx.Module):
    """A neighbour search whose ``update`` decides the rebuild for the whole vmapped batch at once.

    Delegates ``build``/``needs_rebuild``/``allocate`` to ``search``; ``update`` rebuilds every
    member when any member's Verlet skin is used up (``lax.psum`` over ``axis_name``).
    """

    search: eqx.Module
    axis_name: str = eqx.field(static=True, default=AXIS)

    def build(self, position, h, nbrs):
        return self.search.build(position, h, nbrs)

    def needs_rebuild(self, position, h, nbrs):
        return self.search.needs_rebuild(position, h, nbrs)

    def update(self, position, h, nbrs):
        if self.search.skin == 0.0:
            return self.search.build(position, h, nbrs)
        need = jax.lax.psum(self.search.needs_rebuild(position, h, nbrs).astype(jnp.int32), self.axis_name) > 0
        return jax.lax.cond(need, lambda: self.search.build(position, h, nbrs), lambda: nbrs)


def batch_axes(batched, reference):
    """in_axes pytree (0 or None per leaf) and the batch size, comparing leaf ranks with ``reference``."""
    leaves_b, tdef = jax.tree_util.tree_flatten(batched)
    leaves_r, tdef_r = jax.tree_util.tree_flatten(reference)
    if tdef != tdef_r:
        raise ValueError(f"batch: expected a pytree like {type(reference).__name__}, got {tdef}")
    axes, sizes = [], set()
    for b, r in zip(leaves_b, leaves_r):
        b = jnp.asarray(b)
        if b.ndim == r.ndim + 1 and b.shape[1:] == r.shape:
            axes.append(0)
            sizes.add(b.shape[0])
        elif b.shape == r.shape:
            axes.append(None)
        else:
            raise ValueError(f"batch: leaf of shape {b.shape} matches neither {r.shape} (shared) nor "
                             f"[B, *{r.shape}] (batched)")
    if len(sizes) > 1:
        raise ValueError(f"batch: batched leaves disagree on the batch size: {sorted(sizes)}")
    return jax.tree_util.tree_unflatten(tdef, axes), (sizes.pop() if sizes else None)


def sweep(params: Params, **values) -> Params:
    """Params with the named leaves replaced by arrays of B values each (zipped; equal lengths)."""
    from ..checks import check_param_names, check_param_values

    check_param_names(values, params.__dataclass_fields__, where="sweep")
    for k, v in values.items():
        check_param_values(k, v, where="sweep")
    n = {len(np.atleast_1d(v)) for v in values.values()}
    if len(n) != 1:
        raise ValueError(f"sweep: the value lists must have equal lengths, got {sorted(n)}")
    out = params
    for k, v in values.items():
        leaf = getattr(params, k)
        arr = jnp.asarray(np.atleast_1d(v), leaf.dtype)
        if arr.shape[1:] != leaf.shape:
            arr = jnp.broadcast_to(arr.reshape((-1,) + (1,) * leaf.ndim), (arr.shape[0],) + leaf.shape)
        out = eqx.tree_at(lambda p, k=k: getattr(p, k), out, arr)
    return out


def grid(params: Params, **values) -> Params:
    """Params over the Cartesian product of the value lists (batch size = product of lengths)."""
    names = list(values)
    combos = list(itertools.product(*[np.atleast_1d(values[k]).tolist() for k in names]))
    return sweep(params, **{k: [c[i] for c in combos] for i, k in enumerate(names)})


def take(tree, i: int, like=None):
    """Member ``i`` of a batch: every leaf indexed on its leading axis, or, given the unbatched
    pytree ``like`` (e.g. ``scene.params``), only the leaves that carry a batch axis."""
    if like is None:
        return jax.tree_util.tree_map(lambda a: a[i], tree)
    return jax.tree_util.tree_map(lambda a, r: a[i] if jnp.ndim(a) == jnp.ndim(r) + 1 else a, tree, like)


def default_chunk() -> int | None:
    """``chunk="auto"``: 1 on the CPU backend, None (vmap the whole batch) on an accelerator."""
    return 1 if jax.default_backend() == "cpu" else None


def _batch_impl(fn: RolloutFn, params, particles, p_axes, q_axes, chunk=None) -> Rollout:
    """vmap over the batch, or (``chunk`` = c) ``lax.map`` over groups of c members, each group vmapped."""
    run = jax.vmap(lambda p, q: fn(p, q), in_axes=(p_axes, q_axes), axis_name=AXIS)
    if chunk is None:
        return run(params, particles)
    b = _batch_size(params, p_axes, particles, q_axes)
    groups = -(-b // chunk)
    pad = groups * chunk - b
    grouped = lambda a: _pad_leaf(a, pad).reshape((groups, chunk) + a.shape[1:])
    xs = ([grouped(a) for a in _batched_leaves(params, p_axes)],
          [grouped(a) for a in _batched_leaves(particles, q_axes)])

    def group(x):
        return run(_with_batched(params, p_axes, x[0]), _with_batched(particles, q_axes, x[1]))

    out = jax.lax.map(group, xs)
    return jax.tree_util.tree_map(lambda a: a.reshape((groups * chunk,) + a.shape[2:])[:b], out)


def _sharded_impl(fn: RolloutFn, params, particles, p_axes, q_axes, chunk, mesh) -> Rollout:
    """``_batch_impl`` on every device of ``mesh`` for its own slice of the batch axis (``shard_map``)."""
    from jax.sharding import PartitionSpec as P

    name = mesh.axis_names[0]
    spec = lambda tree, axes: _map_axes(lambda a, ax: P() if ax is None else P(name), tree, axes)
    local = lambda p, q: _batch_impl(fn, p, q, p_axes, q_axes, chunk)
    sharded = jax.shard_map(local, mesh=mesh, in_specs=(spec(params, p_axes), spec(particles, q_axes)),
                            out_specs=P(name), check_vma=False)  # every output leaf has the batch axis first
    return sharded(params, particles)


def _axis_leaves(axes):
    return jax.tree_util.tree_leaves(axes, is_leaf=lambda x: x is None)


def _batched_leaves(tree, axes) -> list:
    return [a for a, ax in zip(jax.tree_util.tree_leaves(tree), _axis_leaves(axes)) if ax is not None]


def _with_batched(tree, axes, batched):
    leaves, tdef = jax.tree_util.tree_flatten(tree)
    it = iter(batched)
    return jax.tree_util.tree_unflatten(tdef, [a if ax is None else next(it) for a, ax in zip(leaves, _axis_leaves(axes))])


def _batch_size(params, p_axes, particles, q_axes) -> int:
    leaves = _batched_leaves(params, p_axes) + _batched_leaves(particles, q_axes)
    if not leaves:
        raise ValueError("batch: nothing is batched")
    return leaves[0].shape[0]


def _pad_leaf(a, pad: int):
    return a if not pad else jnp.concatenate([a, jnp.repeat(a[-1:], pad, 0)], 0)




def make_batch(scene, n_steps: int, *, capacity_h_ratio: float, **rollout_options) -> RolloutFn:
    """Host: the rollout used by ``run_batch`` (rebuild synchronised over the batch)."""
    fn = make_rollout(scene, n_steps, capacity_h_ratio=capacity_h_ratio, **rollout_options)
    return fn.with_search(SyncedRebuild(fn.search))


def run_batch(scene, params_batch: Params | None = None, n_steps: int | None = None, *,
              particles_batch: Particles | None = None, save_every: int | None = None, checkpoint_every="auto",
              capacity_h_ratio: float | None = None, neighbor_slack: float = 1.5, mesh=None,
              raise_on_error: bool | None = None, compiler_options: dict | None = None,
              chunk: int | str | None = "auto", max_reallocations: int = 3, neighbor_tiers: int = 2) -> Rollout:
    """Run every member of a batch of parameter sets and/or initial states in one jitted call (vmapped
    groups of ``chunk`` members, one group after another).

    params_batch: Params whose batched leaves have a leading [B] axis (default ``scene.params``);
    particles_batch: likewise for the initial Particles (default ``scene.particles``). Returns a
    ``Rollout`` whose leaves have a leading [B] axis (flags per member). mesh: None (one device),
    True (all devices on one axis) or a one-axis ``jax.sharding.Mesh``. ``raise_on_error``
    (default: True for concrete inputs) raises ``RolloutError`` naming the first failing member.
    compiler_options: XLA options of the jit (see ``make_rollout``). chunk: None vmaps the whole
    batch; c runs groups of c vmapped members one after another (``lax.map``) inside the same jit,
    which keeps the working set of a group in cache; "auto" (default): 1 on CPU, None on an accelerator
    (module docstring). With ``mesh`` each device groups its own members likewise. With concrete inputs a
    neighbour overflow (particles clumping beyond the capacity) grows the capacity on the host and reruns
    the batch, up to ``max_reallocations`` times; under a transformation it is returned as flags.
    """
    from ..checks import check_run_batch_args

    check_run_batch_args(scene, params_batch, n_steps, chunk=chunk, params_type=Params)
    params_batch = scene.params if params_batch is None else params_batch
    particles_batch = scene.particles if particles_batch is None else particles_batch
    n_steps = scene.n_steps if n_steps is None else n_steps
    p_axes, bp = batch_axes(params_batch, scene.params)
    q_axes, bq = batch_axes(particles_batch, scene.particles)
    if bp is not None and bq is not None and bp != bq:
        raise ValueError(f"run_batch: params batch size {bp} != particles batch size {bq}")
    b = bp or bq
    if b is None:
        raise ValueError("run_batch: nothing is batched (give a leaf a leading batch axis, e.g. with sweep())")
    traced = is_traced(params_batch, particles_batch)
    from ..memory import check_rollout_memory

    check_rollout_memory(scene, n_steps, grad=False, batch=b)
    if capacity_h_ratio is None:
        capacity_h_ratio = (float(np.max(np.asarray(scene.params.h_ratio))) if traced
                            else float(np.max(np.asarray(params_batch.h_ratio))))
    chunk = default_chunk() if chunk == "auto" else chunk
    pad = 0
    if mesh is not None and mesh is not False:
        mesh = _mesh(mesh, b)
        n_dev = mesh.devices.size
        pad = (-b) % n_dev
        params_batch, particles_batch = (_pad(params_batch, p_axes, pad), _pad(particles_batch, q_axes, pad))
        params_batch = _shard(params_batch, p_axes, mesh)
        particles_batch = _shard(particles_batch, q_axes, mesh)
    options = None if under_trace(params_batch, particles_batch) else options_key(compiler_options)
    if mesh is None or mesh is False:
        run = jitted(_batch_impl, options, static_argnums=(3, 4, 5))
    else:
        run = functools.partial(jitted(_sharded_impl, options, static_argnums=(3, 4, 5, 6)), mesh=mesh)
    fn = make_batch(scene, n_steps, capacity_h_ratio=capacity_h_ratio, neighbor_slack=neighbor_slack,
                    save_every=save_every, checkpoint_every=checkpoint_every, neighbor_tiers=neighbor_tiers)
    for attempt in range(max_reallocations + 1):
        out = run(fn, params_batch, particles_batch, p_axes, q_axes, chunk)
        if traced or attempt == max_reallocations:
            break
        ovf = np.asarray(out.overflow).ravel()
        retry = [i for i in range(ovf.size) if needs_reallocation(int(ovf[i]), take(out.info, i))]
        if not retry:
            break  # clean, or blow-ups (whose overflow is their consequence): reported below
        fn = _grown(fn, scene, params_batch, particles_batch, retry, int(np.bitwise_or.reduce(ovf[retry])))
    if pad:
        out = jax.tree_util.tree_map(lambda a: a[:b], out)
    if raise_on_error is None:
        raise_on_error = not traced
    if raise_on_error:
        for i in range(b):
            try:
                check(take(out, i), fn)
            except RolloutError as e:
                raise RolloutError(f"batch member {i}: {e}") from None
    return out


def _grown(fn, scene, params_batch, particles_batch, retry: list, code: int):
    """``fn`` with its list grown for the overflow bits ``code`` of the members ``retry``: from the initial state
    of the overflowing member with the largest h (its own counts: the tail's rows and K fit it from the start),
    not from the scene's."""
    nb = eqx.tree_at(lambda n: n.overflow, fn.nbrs, jnp.asarray(code, jnp.int32))
    starts = [(take(particles_batch, i, scene.particles), take(params_batch, i, scene.params)) for i in retry]
    hs = [scene.scheme.smoothing_length(p, q) for p, q in starts]
    worst = int(np.argmax([float(np.max(np.asarray(h))) for h in hs]))
    return dataclasses.replace(fn, nbrs=fn.search.search.reallocate(starts[worst][0].position, hs[worst], nb))


def _mesh(mesh, batch: int):
    """The one-axis mesh of ``mesh=True``: all devices, or the first ``batch`` of them for a smaller batch
    (no device runs only padding)."""
    from jax.sharding import Mesh

    if mesh is True:
        return Mesh(np.array(jax.devices()[:max(1, min(batch, jax.device_count()))]), (MESH_AXIS,))
    if not isinstance(mesh, Mesh) or len(mesh.axis_names) != 1:
        raise ValueError(f"mesh: expected None, False, True or a jax.sharding.Mesh with one axis, got {mesh!r}")
    return mesh


def _map_axes(f, tree, axes):
    """f(leaf, axis) over ``tree`` with the matching 0/None of ``axes`` (None kept as a leaf)."""
    leaves, tdef = jax.tree_util.tree_flatten(tree)
    ax = jax.tree_util.tree_leaves(axes, is_leaf=lambda x: x is None)
    return jax.tree_util.tree_unflatten(tdef, [f(a, x) for a, x in zip(leaves, ax)])


def _pad(tree, axes, pad: int):
    if not pad:
        return tree
    return _map_axes(lambda a, ax: a if ax is None else jnp.concatenate([a, jnp.repeat(a[-1:], pad, 0)], 0),
                     tree, axes)


def _shard(tree, axes, mesh):
    from jax.sharding import NamedSharding
    from jax.sharding import PartitionSpec as P

    name = mesh.axis_names[0]
    return _map_axes(lambda a, ax: jax.device_put(a, NamedSharding(mesh, P() if ax is None else P(name))),
                     tree, axes)


__all__ = ["SyncedRebuild", "batch_axes", "grid", "make_batch", "run_batch", "sweep", "take"]
