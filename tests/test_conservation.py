"""Conservation: mass exactly constant, linear momentum to round-off, antisymmetric pair forces.

* pair forces: m_i a_ij = -m_j a_ji for every pair, each term (pressure, artificial and laminar
  viscosity) and both h averages, with variable h, in float32 and float64;
* periodic Taylor-Green in float64 with a uniform drift added: sum m v changes by ~1e-13;
* a closed box without gravity: a fluid at rest under uniform (background) pressure stays at rest
  (the walls give a full, balanced kernel support, corners included), and a point-symmetric
  vortex keeps zero net momentum (the walls push back symmetrically);
* mass: asserted only through the output round trip (the one code path that could change it in a
  run: the HDF5 writer stores the masses and sums /diagnostics/total_mass): per-particle masses are
  identical in every frame, and total_mass equals the float64 sum of the scene's masses exactly
  (the writer computes it in float64 from the same float32 masses: any cast, reorder or lossy
  storage would change the bits). No run step writes mass, so nothing else is asserted about it.
"""

from __future__ import annotations

import dataclasses

import equinox as eqx
import h5py
import jax
import jax.numpy as jnp
import numpy as np
import pytest
from conftest import run_quiet, tol, wcsph

import jsph
from jsph.geometry import lattice
from jsph.kernels import CubicSpline, QuinticSpline, WendlandC2
from jsph.params import Params
from jsph.physics import ArtificialViscosity, Continuity, LaminarViscosity, PressureGradient
from jsph.physics.pairs import gather
from jsph.physics.pressure import pressure_acceleration
from jsph.physics.viscosity import artificial_viscosity, laminar_viscosity
from jsph.scenes._common import assemble, resolve_options
from jsph.scenes._scene import Scene, stable_dt
from jsph.scenes._walls import tank_walls
from jsph.scheme import Context, Derivatives
from jsph.space import Box
from jsph.state import Particles

TERMS = {
    "pressure": pressure_acceleration,
    "artificial_viscosity": lambda a, b, g: artificial_viscosity(a, b, g, 0.1, 0.2),
    "laminar_viscosity": laminar_viscosity,
}


def _random_periodic(dtype, n_side=10, seed=0):
    rng = np.random.default_rng(seed)
    dx = 1.0 / n_side
    x = np.mod(lattice([0, 0], [1, 1], dx) + rng.uniform(-0.3, 0.3, (n_side**2, 2)) * dx, 1.0)
    n = len(x)
    spacing = dx * rng.uniform(0.8, 1.2, n)  # variable h: h_ij must be symmetric
    rho = 1.0 + 0.05 * rng.normal(size=n)
    m = rho * spacing**2 * rng.uniform(0.9, 1.1, n)
    v = rng.normal(size=(n, 2))
    return Particles.create(x, spacing=spacing, density=rho, mass=m, velocity=v, dtype=dtype)


def _pair_matrices(scheme, p, params):
    """Dense [N, N, d] matrices of m_i * a_ij for each term, as the solver evaluates the pair functions.

    Every j != i is listed as a neighbour (no search needed: W and grad W vanish beyond the support).
    """
    n = p.n
    idx = np.array([[j for j in range(n) if j != i] for i in range(n)], np.int32)

    @jax.jit
    def values(p, params):
        p = eqx.tree_at(lambda q: q.pressure, p, scheme.fluid_pressure(p.density, p.material, params))
        ctx = Context(particles=p, v=p.velocity, v_visc=p.velocity,
                      wall_acceleration=jnp.zeros((0, p.dim), p.position.dtype), dt=None, geometry={},
                      derivatives=Derivatives.zeros(n, p.dim, p.position.dtype))
        view = scheme.view(ctx, params)
        geom = scheme.geometry(p.position, p.h, jnp.asarray(idx), slice(0, n))
        pi = view.rows(slice(0, n))
        pj = gather(view.pad(), geom.j)
        lift = lambda t: jax.vmap(jax.vmap(t, in_axes=(None, 0, 0)), in_axes=(0, 0, 0))(pi, pj, geom)
        return {k: lift(t) * p.mass[:, None, None] for k, t in TERMS.items()}

    out = {}
    rows = np.repeat(np.arange(n)[:, None], n - 1, axis=1)
    for k, vals in values(p, params).items():
        f = np.zeros((n, n, p.dim), vals.dtype)
        f[rows, idx] = np.asarray(vals)
        out[k] = f
    return out


@pytest.mark.parametrize("h_average", ["mean", "kernel"])
@pytest.mark.parametrize(
    "kernel", [CubicSpline(), WendlandC2(), QuinticSpline()], ids=lambda k: type(k).__name__
)
def test_pair_forces_antisymmetric(dtype, kernel, h_average):
    """m_i a_ij = -m_j a_ji for pressure, artificial and laminar viscosity (variable h, periodic)."""
    p = _random_periodic(dtype)
    box = Box([0, 0], [1, 1], periodic=(True, True))
    scheme = wcsph(box, p.n, 0, kernel=kernel, h_average=h_average)
    params = Params.create(dim=2, c0=10.0, rho0=1.0, viscosity=0.01, background_pressure=1.0, dtype=dtype)
    for term, f in _pair_matrices(scheme, p, params).items():
        scale = np.abs(f).max()
        assert scale > 0, term
        err = np.abs(f + np.transpose(f, (1, 0, 2))).max() / scale
        print(f"pair antisymmetry [{dtype} {type(kernel).__name__} {h_average} {term}]: {err:.1e}")
        assert err < tol(dtype)["sym"] * 10, (term, err)
        # what the solver adds up: the total pair force vanishes
        total = np.abs(f.sum(axis=(0, 1))).max() / np.abs(f).sum(axis=(0, 1)).max()
        assert total < tol(dtype)["sym"] * 10, (term, total)


def _tgv(dx, dtype="float64", drift=(0.3, -0.2), **kw):
    # the plain shift with a background pressure and the symmetric pressure form: every momentum term
    # antisymmetric (the consistent shift's ALE correction (grad u) du is not a pair force: test_ale.py measures
    # its momentum change; nor is the scene's default difference-form pressure gradient)
    kw = {"ale": False, "background_pressure": 1.0, "pressure": "symmetric", **kw}
    scene = jsph.make_scene("taylor_green", dx=dx, dtype=dtype, **kw)
    p = scene.particles
    v = p.velocity + jnp.asarray(drift, p.velocity.dtype)
    return dataclasses.replace(scene, particles=eqx.tree_at(lambda s: s.velocity, p, v))


def _momentum(path):
    with h5py.File(path, "r") as f:
        m = f["particles/mass"][:]
        v = f["particles/velocity"][:]
        kind = f["particles/kind"][0]
    fl = kind == 0
    mom = np.einsum("fn,fnd->fd", m[:, fl], v[:, fl])
    scale = np.einsum("fn,fn->f", m[:, fl], np.linalg.norm(v[:, fl], axis=-1))
    return mom, scale, m


def test_momentum_round_off_periodic_tgv_float64(outdir):
    """Periodic TGV (shifting on, laminar viscosity, background pressure) with a uniform drift:
    |sum m v(t) - sum m v(0)| / sum m |v| at round-off (~1e-13 at most) over 150 steps."""
    scene = _tgv(1 / 20, alpha=0.05)  # artificial viscosity on too
    t_end = 150 * scene.dt
    run_quiet(scene, outdir, t_end=t_end, n_frames=5)
    mom, scale, m = _momentum(f"{outdir}/taylor_green.h5")
    rel = np.abs(mom - mom[0]).max() / scale[0]
    print(f"TGV float64 momentum: |P(t) - P(0)| / sum m|v| = {rel:.2e} over 150 steps")
    assert rel < tol("float64")["momentum"], rel
    assert np.all(m == m[0]), "masses never change"


def test_momentum_float32_tgv(outdir):
    """The same in float32: conserved to float32 round-off (1e-5 relative over 150 steps). x64 is on
    for the test session, and the float32 run must still be float32 throughout."""
    scene = _tgv(1 / 20, dtype="float32")
    assert scene.particles.position.dtype == jnp.float32
    assert all(leaf.dtype == jnp.float32 for leaf in jax.tree_util.tree_leaves(scene.params))
    run_quiet(scene, outdir, t_end=150 * scene.dt, n_frames=3)
    mom, scale, _ = _momentum(f"{outdir}/taylor_green.h5")
    print(f"TGV float32 momentum: {np.abs(mom - mom[0]).max() / scale[0]:.2e} over 150 steps")
    assert np.abs(mom - mom[0]).max() / scale[0] < tol("float32")["momentum"]
    with h5py.File(f"{outdir}/taylor_green.h5", "r") as f:
        for k in ("position", "velocity", "density", "pressure", "mass", "h"):
            assert f["particles"][k].dtype == np.float32, k


def closed_box_scene(*, n_side=14, velocity="vortex", background_pressure=0.0, dtype="float64", alpha=0.05):
    """Fluid filling a closed square tank (walls on all four sides, lid included), no gravity."""
    opts = resolve_options("closed_box", {}, {"dtype": dtype})
    kernel = CubicSpline()
    h_ratio = kernel.default_h_ratio
    dx = 1.0 / n_side
    layers = 3
    fluid = lattice([0, 0], [1, 1], dx)
    walls = tank_walls([0, 0], [1, 1], dx, layers, open_top=False)
    u = np.zeros_like(fluid)
    if velocity == "vortex":  # point-symmetric about (0.5, 0.5): v(1 - x) = -v(x)
        X, Y = fluid[:, 0], fluid[:, 1]
        u = np.stack([-np.sin(np.pi * X) * np.cos(np.pi * Y), np.cos(np.pi * X) * np.sin(np.pi * Y)], 1)
        u[:, 0] += (
            0.3 * np.sin(2 * np.pi * X) * np.sin(np.pi * Y) ** 2
        )  # break the mirror symmetries, keep the point one
    c0 = 20.0
    box = Box([-1, -1], [2, 2])
    p, scheme, search, dt_ = assemble(
        fluid_x=fluid,
        fluid_dx=dx,
        wall_x=walls,
        wall_dx=dx,
        rho_fluid=1000.0,
        rho_wall=1000.0,
        box=box,
        opts=opts,
        kernel=kernel,
        h_ratio=h_ratio,
        velocity=u,
        terms=(Continuity(), PressureGradient(), ArtificialViscosity(), LaminarViscosity()),
    )
    params = Params.create(
        dim=2,
        h_ratio=h_ratio,
        alpha=alpha,
        c0=c0,
        rho0=1000.0,
        viscosity=1.0,
        background_pressure=background_pressure,
        dtype=dt_,
    )
    dt = stable_dt(h_min=h_ratio * dx, c0=c0, u_ref=1.0, nu=1e-3)
    return Scene("closed_box", opts, p, params, scheme, dt, 100 * dt, search)


def test_closed_box_rest_under_uniform_pressure_stays_at_rest(outdir):
    """No gravity, fluid at rest, uniform pressure p_b = 1e4 Pa everywhere: every force cancels on
    the lattice (walls included, corners included), so the fluid stays at rest to round-off."""
    scene = closed_box_scene(velocity="rest", background_pressure=1e4)
    run_quiet(scene, outdir, t_end=100 * scene.dt, n_frames=2)
    with h5py.File(f"{outdir}/closed_box.h5", "r") as f:
        v = f["particles/velocity"][-1]
        x0, x1 = f["particles/position"][0], f["particles/position"][-1]
        rho = f["particles/density"][-1]
    # a pressure force of order p_b / (rho dx) = 140 m/s^2 cancels to this level
    print(
        f"closed box at rest, p_b = 1e4 Pa, 100 steps: max|v| = {np.abs(v).max():.1e} m/s, "
        f"max|dx| = {np.abs(x1 - x0).max():.1e} m"
    )
    assert np.abs(v).max() < 1e-10, np.abs(v).max()
    assert np.abs(x1 - x0).max() < 1e-12
    # fluid, and walls (those without fluid neighbours take the background pressure, hence rho0)
    np.testing.assert_allclose(rho, 1000.0, rtol=1e-12)


def test_closed_box_point_symmetric_vortex_keeps_zero_momentum(outdir):
    """No gravity, a point-symmetric vortex in a closed box: net fluid momentum stays ~0 (symmetric
    wall forces), the masses never change, and the kinetic energy does not grow."""
    scene = closed_box_scene()
    run_quiet(scene, outdir, t_end=200 * scene.dt, n_frames=4)
    mom, scale, m = _momentum(f"{outdir}/closed_box.h5")
    print(f"closed box vortex, 200 steps: max |sum m v| / sum m|v| = {np.abs(mom).max() / scale[0]:.1e}")
    assert np.abs(mom).max() / scale[0] < 1e-12, np.abs(mom).max() / scale[0]
    assert np.all(m == m[0])
    with h5py.File(f"{outdir}/closed_box.h5", "r") as f:
        ke = f["diagnostics/kinetic_energy"][:]
        tm = f["diagnostics/total_mass"][:]
    assert np.all(tm == tm[0])
    assert ke[-1] < ke[0]


def test_total_mass_exactly_constant_dam_break(outdir):
    """Free-surface run with walls and delta-SPH, through the HDF5 output: masses and total mass
    bit-identical in every frame and equal to the scene's (see the module docstring)."""
    scene = jsph.make_scene("dam_break", dx=0.05715 / 8, dtype="float32")
    run_quiet(scene, outdir, t_end=60 * scene.dt, n_frames=3)
    with h5py.File(f"{outdir}/dam_break.h5", "r") as f:
        m = f["particles/mass"][:]
        tm = f["diagnostics/total_mass"][:]
    assert np.all(m == m[0]) and np.all(tm == tm[0])
    assert tm[0] == float(np.sum(np.asarray(scene.particles.mass).astype(np.float64)))
    assert np.array_equal(m[0], np.asarray(scene.particles.mass))
