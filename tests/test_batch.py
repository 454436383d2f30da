"""run_batch: one vmapped jit over parameter sets and initial states equals the unbatched runs;
flags per member; sharding over 2 CPU devices (subprocess) equals the unsharded run."""

import os
import subprocess
import sys
import textwrap

import equinox as eqx
import jax.numpy as jnp
import numpy as np
import pytest

import jsph
from jsph.run.batch import batch_axes, grid, run_batch, sweep, take
from jsph.run.flags import RolloutError
from jsph.run.rollout import make_rollout

FAST_COMPILE = {"xla_backend_optimization_level": 0}
N_STEPS = 12
RTOL = {jnp.float64: 1e-10}


@pytest.fixture(scope="module")
def scene():
    return jsph.make_scene("taylor_green", dx=1 / 16, dtype="float64")


def test_sweep_grid_and_axes(scene):
    pb = sweep(scene.params, h_ratio=[1.1, 1.2], c0=[9.0, 11.0])
    axes, b = batch_axes(pb, scene.params)
    assert b == 2 and axes.h_ratio == 0 and axes.c0 == 0 and axes.alpha is None
    assert pb.c0.shape == (2, 1)
    g = grid(scene.params, h_ratio=[1.1, 1.2, 1.3], alpha=[0.0, 0.1])
    assert g.h_ratio.shape == (6,) and g.alpha.shape == (6,)
    with pytest.raises(ValueError, match="equal lengths"):
        sweep(scene.params, h_ratio=[1.1, 1.2], c0=[9.0])
    with pytest.raises(ValueError, match="nothing is batched"):
        run_batch(scene, scene.params, 2)


def test_batch_equals_unbatched_runs_and_flags_members(scene):
    """Three members differing in h_ratio AND initial velocity; the third exceeds the capacity
    (allocated for h_ratio <= 1.3): without reallocation it alone is flagged, and a non-traced call names
    it; by default the batch grows the list on the host and reruns, so every member then equals its own
    run. The chunked form (lax.map over groups) gives the same members."""
    hs = [1.1, 1.23, 1.6]
    scales = [1.0, 0.8, 1.2]
    pb = sweep(scene.params, h_ratio=hs)
    p0 = scene.particles
    qb = eqx.tree_at(lambda p: p.velocity, p0, jnp.stack([s * p0.velocity for s in scales]))
    out = run_batch(scene, pb, N_STEPS, particles_batch=qb, capacity_h_ratio=1.3, raise_on_error=False,
                    compiler_options=FAST_COMPILE, save_every=6, max_reallocations=0)
    assert out.final.position.shape == (3,) + p0.position.shape
    assert out.frames.position.shape == (3, 3) + p0.position.shape
    np.testing.assert_array_equal(np.asarray(out.overflow) != 0, [False, False, True])
    fn = make_rollout(scene, N_STEPS, capacity_h_ratio=1.3, compiler_options=FAST_COMPILE, save_every=6)
    for i in range(2):
        ref = fn(take(pb, i, scene.params), take(qb, i, p0))
        got = take(out, i)
        assert int(ref.overflow) == 0 and int(got.bad) == 0
        for name in ("position", "velocity", "density", "pressure", "h"):
            np.testing.assert_allclose(np.asarray(getattr(got.final, name)), np.asarray(getattr(ref.final, name)),
                                       rtol=RTOL[jnp.float64], atol=1e-12)
        np.testing.assert_allclose(np.asarray(got.info.kinetic_energy), np.asarray(ref.info.kinetic_energy),
                                   rtol=RTOL[jnp.float64])
        # the batch rebuilds when any member needs it: at least as often as each member alone
        assert int(np.sum(got.info.rebuilt)) >= int(np.sum(ref.info.rebuilt))
    with pytest.raises(RolloutError, match="batch member 2: neighbour list full"):
        run_batch(scene, pb, N_STEPS, particles_batch=qb, capacity_h_ratio=1.3, compiler_options=FAST_COMPILE,
                  save_every=6, max_reallocations=0)
    healed = run_batch(scene, pb, N_STEPS, particles_batch=qb, capacity_h_ratio=1.3, compiler_options=FAST_COMPILE,
                       save_every=6)
    assert np.all(np.asarray(healed.overflow) == 0)
    ref2 = make_rollout(scene, N_STEPS, capacity_h_ratio=1.6, compiler_options=FAST_COMPILE, save_every=6)(
        take(pb, 2, scene.params), take(qb, 2, p0))
    np.testing.assert_allclose(np.asarray(healed.final.position[2]), np.asarray(ref2.final.position),
                               rtol=RTOL[jnp.float64], atol=1e-12)
    # the default (chunk "auto": one member at a time on CPU) against groups of 2 vmapped members one
    # after another (lax.map; 3 members -> one padded group) and the whole batch in one vmap
    for chunk in (2, None):
        out_c = run_batch(scene, pb, N_STEPS, particles_batch=qb, capacity_h_ratio=1.3, raise_on_error=False,
                          compiler_options=FAST_COMPILE, save_every=6, chunk=chunk, max_reallocations=0)
        np.testing.assert_array_equal(np.asarray(out_c.overflow), np.asarray(out.overflow))
        for i in range(2):
            np.testing.assert_allclose(np.asarray(out_c.final.position[i]), np.asarray(out.final.position[i]),
                                       rtol=RTOL[jnp.float64], atol=1e-12)
            np.testing.assert_allclose(np.asarray(out_c.frames.velocity[i]), np.asarray(out.frames.velocity[i]),
                                       rtol=RTOL[jnp.float64], atol=1e-12)


SHARDED = textwrap.dedent("""
    import jax, numpy as np
    jax.config.update("jax_enable_x64", True)
    import jsph
    from jsph.run.batch import sweep
    assert jax.device_count() == 2, jax.devices()
    s = jsph.make_scene("taylor_green", dx=1 / 16, dtype="float64")
    pb = sweep(s.params, h_ratio=[1.1, 1.2, 1.3])  # odd size: padded to 4 over 2 devices
    opts = {"xla_backend_optimization_level": 0}
    a = jsph.run_batch(s, pb, 8, mesh=True, compiler_options=opts)               # chunk "auto": 1 on CPU
    v = jsph.run_batch(s, pb, 8, mesh=True, chunk=None, compiler_options=opts)   # each device: one vmap
    b = jsph.run_batch(s, pb, 8, chunk=None, compiler_options=opts)
    assert a.final.position.shape[0] == 3 and v.final.position.shape[0] == 3
    # the sharded program may sum in another order: float64 round-off of 8 steps of pair sums of O(1)
    # values, O(1e-14) absolute (2.2e-14 measured on one of 768 velocities with the consistent shift)
    # the rebuild record is not physics: a vmapped group rebuilds when any of its members needs it
    # (SyncedRebuild), so a member grouped differently (alone with chunk 1, two per device) rebuilds at
    # other steps, with the same lists up to pairs outside the support (exactly zero contributions)
    leaves = lambda r: [(jax.tree_util.keystr(k), x) for k, x in jax.tree_util.tree_leaves_with_path(r)
                        if "rebuilt" not in jax.tree_util.keystr(k)]
    for (kx, x), (_, y), (_, z) in zip(leaves(a), leaves(v), leaves(b)):
        np.testing.assert_allclose(np.asarray(x), np.asarray(z), rtol=1e-12, atol=1e-13, err_msg=kx)
        np.testing.assert_allclose(np.asarray(y), np.asarray(z), rtol=1e-12, atol=1e-13, err_msg=kx)
    assert len(leaves(a)) >= 10 and any("position" in k for k, _ in leaves(a))
    assert len(a.final.position.sharding.device_set) == len(v.final.position.sharding.device_set)
    # one member and two devices: mesh=True uses one device (none runs only padding), same result
    one = sweep(s.params, h_ratio=[1.2])
    m1 = jsph.run_batch(s, one, 8, mesh=True, compiler_options=opts)
    u1 = jsph.run_batch(s, one, 8, chunk=None, compiler_options=opts)
    np.testing.assert_allclose(np.asarray(m1.final.position), np.asarray(u1.final.position), rtol=1e-12, atol=1e-13)
    assert m1.final.position.shape[0] == 1 and len(m1.final.position.sharding.device_set) == 1
    print("sharded over", len(a.final.position.sharding.device_set), "devices: equal")
""")


def test_sharded_batch_equals_unsharded():
    env = {**os.environ, "XLA_FLAGS": "--xla_force_host_platform_device_count=2", "JAX_PLATFORMS": "cpu"}
    r = subprocess.run([sys.executable, "-c", SHARDED], env=env, capture_output=True, text=True, timeout=600,
                       check=False)
    assert r.returncode == 0, r.stderr[-3000:]
    assert "sharded over 2 devices: equal" in r.stdout
