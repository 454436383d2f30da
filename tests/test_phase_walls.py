"""Wall state per neighbouring phase (Adami et al. 2012 taken per material, ``jsph/physics/walls.py``).

Reference: a two-layer column at rest (hysing_tc1's box, liquid below y = 1, the light phase above, each with
its own uniform density and its exactly linear hydrostatic pressure). Adami's extrapolation is exact for a
linear pressure field of one density, so per phase every wall row's p_w^m must be phase m's own hydrostatic
line continued to the wall particle (to round-off in float64), whereas the state summed over both phases is
off near the interface by a fraction of (rho_heavy - rho_light) g h (the light phase's pressures enter the
average without the heavy density's hydrostatic correction).
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

import jsph
from jsph.physics.walls import WALL_PHASE, phase_wall_view
from jsph.scheme.context import Context, Derivatives
from jsph.scheme.stages import WallBoundary

Y_I, TOP = 1.0, 2.0  # interface height, top of the box


def _two_layer(dx=0.05):
    scene = jsph.make_scene("hysing_tc1", dx=dx, dtype="float64", time_step="fixed", sigma=0.0,
                            wall_phases="per_phase")
    p, params, nf = scene.particles, scene.params, scene.scheme.n_fluid
    rho0 = np.asarray(params.rho0)
    g0 = -float(np.asarray(params.gravity)[1])
    y = np.asarray(p.position)[:, 1]
    mat = np.asarray(p.material).copy()
    mat[:nf] = np.where(y[:nf] > Y_I, 1, 0)

    def hydro(m, yy):  # phase m's hydrostatic line, p = 0 at the top
        return np.where(m == 1, rho0[1] * g0 * (TOP - yy), rho0[1] * g0 * (TOP - Y_I) + rho0[0] * g0 * (Y_I - yy))

    rho = np.asarray(p.density).copy()
    pres = np.asarray(p.pressure).copy()
    rho[:nf], pres[:nf] = rho0[mat[:nf]], hydro(mat[:nf], y[:nf])
    p = eqx.tree_at(lambda q: (q.material, q.density, q.pressure), p,
                    (jnp.asarray(mat, p.material.dtype), jnp.asarray(rho), jnp.asarray(pres)))
    return scene, p, hydro


def _wall_stage(scene, p):
    """Run the scheme's WallBoundary on the state ``p`` (at rest): (context after it, the stage, neighbours)."""
    scheme, params = scene.scheme, scene.params
    h = scheme.smoothing_length(p, params)
    p = eqx.tree_at(lambda q: q.h, p, h)
    nbrs = scene.search.allocate(p.position, h)
    lay = scheme.layout
    geometry = {"boundary": scheme.geometry(p.position, h, nbrs, lay.boundary)}
    v = jnp.zeros_like(p.position)
    ctx = Context(particles=p, v=v, v_visc=v, wall_acceleration=jnp.zeros((lay.n - lay.n_fluid, scheme.dim)),
                  dt=None, geometry=geometry, derivatives=Derivatives.zeros(lay.n_fluid, scheme.dim, v.dtype, 0))
    (stage,) = [s for s in scheme.stages if isinstance(s, WallBoundary)]
    return stage(scheme, ctx, params), stage, nbrs


def test_wall_pressure_per_phase_is_each_phases_own_hydrostatic_line():
    scene, p, hydro = _two_layer()
    ctx, stage, nbrs = _wall_stage(scene, p)
    assert stage.per_phase, "wall_phases=per_phase reaches the wall stage"
    rows = scene.scheme.layout.boundary
    table = np.asarray(ctx.aux[WALL_PHASE])[rows]  # [n_walls, 2 materials, (rho, p, c)]
    y_w = np.asarray(p.position)[rows, 1]
    dense = np.asarray(nbrs.dense())[rows]
    nf = scene.scheme.n_fluid
    mat = np.asarray(p.material)
    scale = float(np.asarray(scene.params.rho0)[0]) * 0.98 * 0.05  # rho_heavy g dx
    near = {m: np.array([np.any((r < nf) & (mat[np.minimum(r, len(mat) - 1)] == m)) for r in dense])
            for m in (0, 1)}  # wall rows with a fluid neighbour of phase m
    for m in (0, 1):
        assert near[m].sum() > 20
        err = np.abs(table[near[m], m, 1] - hydro(m, y_w[near[m]]))
        assert err.max() < 1e-9 * scale, (m, err.max())  # exact for a linear field of one density
    # the one state from both phases together (the wall rows' own pressure, the default "together") is off
    # where a wall row sees both (the side walls at y ~ 1)
    both = near[0] & near[1]
    combined = np.asarray(ctx.particles.pressure)[rows]
    off = np.abs(combined[both] - hydro(0, y_w[both]))
    assert both.sum() >= 4 and off.max() > 0.1 * scale, off.max()
    # density from each phase's own EOS
    params = scene.params
    for m in (0, 1):
        rho_eos = scene.scheme.eos.density(jnp.asarray(table[:, m, 1]), params.rho0[m], params.c0[m],
                                           params.gamma[m], params.background_pressure[m])
        np.testing.assert_allclose(table[:, m, 0], np.asarray(rho_eos), rtol=1e-12)


def test_a_fluid_row_sees_a_wall_row_as_its_own_phase_and_fluid_rows_unchanged():
    scene, p, _ = _two_layer()
    ctx, _, _ = _wall_stage(scene, p)
    view = scene.scheme.view(ctx, scene.params)
    nf = scene.scheme.n_fluid
    mat = np.asarray(p.material)
    light = int(np.flatnonzero(mat[:nf] == 1)[0])
    heavy = int(np.flatnonzero(mat[:nf] == 0)[0])
    wall, other = nf + 5, heavy + 1

    def one(k):  # particle k's view (scalars and [d] vectors, as a pair term gets it)
        return jax.tree_util.tree_map(lambda a: a[k], view)

    table = np.asarray(ctx.aux[WALL_PHASE])[wall]
    params = scene.params
    rho0, c0, gamma = (np.asarray(a) for a in (params.rho0, params.c0, params.gamma))
    volume = float(np.asarray(p.mass)[wall]) / rho0[mat[wall]]
    for i, m in ((light, 1), (heavy, 0)):
        seen = phase_wall_view(one(i), one(wall), params)
        assert (float(seen.rho), float(seen.p), float(seen.c)) == tuple(float(v) for v in table[m])
        np.testing.assert_allclose(float(seen.m), rho0[m] * volume, rtol=1e-14)  # rho0_m V_w
        np.testing.assert_allclose(float(seen.c), c0[m] * (table[m, 0] / rho0[m]) ** (0.5 * (gamma[m] - 1)),
                                   rtol=1e-14)  # Tait's sound speed of phase m at rho_w^m
        assert float(seen.mu) == float(np.asarray(params.viscosity)[m])
        assert int(seen.material) == int(mat[wall])  # the same-phase masks are unchanged
        same = phase_wall_view(one(i), one(other), scene.params)  # a fluid neighbour is left as it is
        assert all(float(getattr(same, f)) == float(getattr(one(other), f)) for f in ("rho", "p", "m", "c", "mu"))
