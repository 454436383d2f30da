"""Bubble scenes' side boundaries: ``sides="symmetric"`` (periodic side axes, the planes of symmetry of a bubble
centred between the side walls: Hysing's free slip exactly) against the dummy free-slip walls."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import jsph
from jsph.scheme.stages import WallBoundary


def _wall_stage(scene):
    return next(s for s in scene.scheme.stages if isinstance(s, WallBoundary))


def test_symmetric_sides_replace_the_side_walls_by_periodic_axes():
    walls = jsph.make_scene("hysing_tc1", dx=0.05)
    sym = jsph.make_scene("hysing_tc1", dx=0.05, sides="symmetric")
    assert sym.scheme.box.periodic == (True, False) and walls.scheme.box.periodic == (False, False)
    assert (sym.scheme.box.lo[0], sym.scheme.box.hi[0]) == (0.0, 1.0)
    nf = sym.scheme.n_fluid
    assert nf == walls.scheme.n_fluid  # the same fluid, particle for particle
    np.testing.assert_array_equal(np.asarray(sym.particles.position[:nf]), np.asarray(walls.particles.position[:nf]))
    xw = np.asarray(sym.particles.position[nf:])
    assert len(xw) and np.all((xw[:, 0] > 0) & (xw[:, 0] < 1)), "no wall particle beside the fluid: only top and bottom"
    assert np.all((xw[:, 1] < 0) | (xw[:, 1] > 2))
    assert _wall_stage(sym).free_slip == () and _wall_stage(walls).free_slip == ((0, 0.0, 1.0),)


def test_symmetric_sides_keep_the_flow_mirror_symmetric():
    """The periodic flow of a centred bubble is mirror-symmetric about x = 0.5 and hence about the seam x = 0:
    there u_x = 0 and d u_y / dx = 0 (free slip). 40 float64 steps of TC1 at r0/dx = 5: every particle's mirror
    partner has u_x' = -u_x, u_y' = u_y, x' = 1 - x. Tolerance 1e-9 of max |u|: exact in exact arithmetic; the
    sums run in a different order for the two partners (round-off ~1e-15 per step, amplified by the flow)."""
    scene = jsph.make_scene("hysing_tc1", dx=0.05, sides="symmetric", dtype="float64", time_step="fixed")
    nf = scene.scheme.n_fluid
    x0 = np.asarray(scene.particles.position[:nf])
    key = {(round(a, 9), round(b, 9)): i for i, (a, b) in enumerate(x0)}
    partner = np.array([key[(round(1.0 - a, 9), round(b, 9))] for a, b in x0])
    final = jsph.make_rollout(scene, 40)(scene.params).final
    u = np.asarray(final.velocity[:nf])
    x = np.asarray(final.position[:nf])
    scale = np.max(np.abs(u))
    assert scale > 1e-3, "the bubble moves"
    np.testing.assert_allclose(u[partner, 0], -u[:, 0], atol=1e-9 * scale)
    np.testing.assert_allclose(u[partner, 1], u[:, 1], atol=1e-9 * scale)
    m = np.mod(x[partner, 0] + x[:, 0], 1.0)
    np.testing.assert_allclose(np.minimum(m, 1.0 - m), 0.0, atol=1e-12)  # x' = 1 - x on the periodic axis


def test_symmetric_sides_reject_what_they_cannot_represent():
    with pytest.raises(ValueError, match="dx: sides='symmetric'.*whole number"):
        jsph.make_scene("hysing_tc1", dx=0.03, sides="symmetric")
    with pytest.raises(ValueError, match="sides: 'symmetric' is for uniform models"):
        jsph.make_scene("hysing_tc1", dx=0.025, sides="symmetric", graded=2)
    from jsph.scenes import hysing_tc1
    from jsph.scenes._bubble import build_bubble

    off = dataclasses.replace(hysing_tc1.CASE, centres=((0.4, 0.5),))
    with pytest.raises(ValueError, match="centred between the side walls"):
        build_bubble(off, {"dx": 0.05, "sides": "symmetric"})
    with pytest.raises(ValueError, match="sides"):
        jsph.make_scene("hysing_tc1", sides="mirror")


def test_free_slip_side_walls_push_along_their_normal_only():
    """``side_push="normal"`` (default) against "full": one right-hand side of TC1 (r0/dx = 5, float64, a random
    velocity field). The side walls' pressure loses its tangential (y) part, so the x accelerations agree to
    round-off everywhere (1e-12 of the largest), the y accelerations too on the fluid rows beyond the walls'
    reach (x in [2.5 h, 1 - 2.5 h]), and differ next to the side walls; the classification: side rows push along
    x only, corner / bottom / top rows and fluid rows along both axes."""
    import jax
    import jax.numpy as jnp
    from jsph.driver.chunk import init_run
    from jsph.physics.walls import side_wall_axes

    acc = {}
    for push in ("normal", "full"):
        scene = jsph.make_scene("hysing_tc1", dx=0.05, dtype="float64", time_step="fixed", side_push=push)
        state, _ = init_run(scene)
        v = jax.random.normal(jax.random.PRNGKey(0), state.particles.velocity.shape, jnp.float64) * 0.1
        _, d = scene.scheme.rhs(state.particles, state.nbrs, scene.params, v, None)
        acc[push] = np.asarray(d.acceleration)
    w = _wall_stage(scene)
    assert w.inner == () and _wall_stage(jsph.make_scene("hysing_tc1", dx=0.05)).inner == ((0.0, 0.0), (1.0, 2.0))
    nf = scene.scheme.n_fluid
    x = np.asarray(scene.particles.position)
    scale = np.max(np.abs(acc["full"]))
    np.testing.assert_allclose(acc["normal"][:, 0], acc["full"][:, 0], atol=1e-12 * scale)
    h = float(scene.particles.h[0])
    far = (x[:nf, 0] > 2.5 * h) & (x[:nf, 0] < 1 - 2.5 * h)
    np.testing.assert_allclose(acc["normal"][far, 1], acc["full"][far, 1], atol=1e-12 * scale)
    assert np.max(np.abs(acc["normal"][~far, 1] - acc["full"][~far, 1])) > 1e-6 * scale, "side walls' tangential part"
    axes = np.asarray(side_wall_axes(scene.particles.position, nf, ((0, 0.0, 1.0),), ((0.0, 0.0), (1.0, 2.0))))
    wall = np.arange(len(x)) >= nf
    side = wall & ((x[:, 0] < 0) | (x[:, 0] > 1)) & (x[:, 1] > 0) & (x[:, 1] < 2)
    np.testing.assert_array_equal(axes[side], np.tile([1.0, 0.0], (side.sum(), 1)))
    np.testing.assert_array_equal(axes[~side], np.ones(((~side).sum(), 2)))
