"""Consistent shifting (``jsph/physics/ale.py``, Sun et al. 2019) against NumPy brute force and exact fields.

* the shifting velocity du, the ALE density rate du . grad rho and velocity correction (grad u) du of one
  right-hand side equal double loops over all pairs written here from the formulas (float64, 1e-10);
* linear density and velocity fields on a lattice: the corrections are du . (M grad rho) and (grad u) M^T du at
  interior particles, M = -sum_j x_ij (x) grad_i W_ij V_j the lattice's first moment (1e-9: round-off), and
  M is the identity to 1 % (the lattice sum of the cubic spline at h = 1.23 dx: 0.3 % measured), i.e. the
  corrections are du . grad rho and (grad u) du to that accuracy;
* the integrator drifts a particle by dt v^{n+1/2} and then shifts it by dt du evaluated at the drifted positions;
* the momentum the consistent shift adds is exactly that of its velocity correction (the rest cancels).
(The accuracy it buys is pinned by tests/test_validation.py: Taylor-Green and the lid-driven cavity.)
"""

from __future__ import annotations

import jax.numpy as jnp
import numpy as np
from _cubic import cubic_grad as _grad
from _cubic import cubic_w as _w

from jsph.geometry import lattice
from jsph.layout import Layout
from jsph.neighbors import AllPairs
from jsph.params import Params
from jsph.physics import Continuity, LaminarViscosity, PressureGradient
from jsph.physics.ale import SHIFT_VELOCITY, ale_shifting_terms
from jsph.scheme import Scheme, wcsph_stages
from jsph.space import Box
from jsph.state import Particles

MA = 0.1
C0 = 10.0


def _periodic(n=12, jitter=0.2, seed=0):
    rng = np.random.default_rng(seed)
    dx = 1.0 / n
    x = lattice([0, 0], [1, 1], dx) + rng.uniform(-jitter, jitter, (n * n, 2)) * dx
    x = np.mod(x, 1.0)
    spacing = dx * rng.uniform(0.97, 1.03, n * n)
    rho = 1.0 + 0.01 * rng.normal(size=n * n)
    m = spacing**2 * rng.uniform(0.95, 1.05, n * n)
    v = rng.normal(size=(n * n, 2))
    return x, v, rho, m, spacing


def _scheme(n, box):
    terms = (Continuity(), PressureGradient(), LaminarViscosity(), *ale_shifting_terms())
    return Scheme(box=box, layout=Layout.from_counts(n, 0), stages=wcsph_stages(terms, walls=False))


def _reference(x, v, rho, m, h, h_ratio):
    """du, d rho/dt (continuity + ALE), ALE acceleration by double loops (periodic unit box)."""
    n = len(x)
    vol = m / rho
    du = np.zeros((n, 2))
    for i in range(n):
        w_dx = _w(h[i] / h_ratio, h[i])
        for j in range(n):
            xij = x[i] - x[j]
            xij -= np.round(xij)
            hij = 0.5 * (h[i] + h[j])
            du[i] += (1 + 0.2 * (_w(np.linalg.norm(xij), hij) / w_dx) ** 4) * _grad(xij, hij) * vol[j]
        du[i] *= -MA * C0 * (2 * h[i]) ** 2 / h[i]
    drho_ale = np.zeros(n)
    acc_ale = np.zeros((n, 2))
    for i in range(n):
        for j in range(n):
            xij = x[i] - x[j]
            xij -= np.round(xij)
            g = _grad(xij, 0.5 * (h[i] + h[j]))
            drho_ale[i] += (rho[j] - rho[i]) * (du[i] @ g) * vol[j]
            acc_ale[i] += (v[j] - v[i]) * (du[i] @ g) * vol[j]
    return du, drho_ale, acc_ale


def _evaluate(scheme, x, v, rho, m, spacing, h_ratio, dt, terms_only=False):
    box = scheme.box
    p = Particles.create(x, spacing=spacing, density=rho, mass=m, velocity=v, h_ratio=h_ratio, dtype=jnp.float64)
    params = Params.create(dim=2, h_ratio=h_ratio, c0=C0, rho0=1.0, viscosity=0.0, shifting=MA, dtype=jnp.float64)
    nbrs = AllPairs(box, kappa=2.0).allocate(p.position, p.h)
    return p, scheme.rhs(p, nbrs, params, p.velocity, None if dt is None else jnp.float64(dt)), params, nbrs


def test_ale_terms_match_numpy_loops():
    x, v, rho, m, spacing = _periodic()
    h_ratio = 1.23
    box = Box([0, 0], [1, 1], periodic=(True, True))
    n = len(x)
    dt = 1e-3
    ale = _scheme(n, box)
    plain = Scheme(box=box, layout=Layout.from_counts(n, 0),
                   stages=wcsph_stages((Continuity(), PressureGradient(), LaminarViscosity()), walls=False))
    _, (_, d_ale), _, _ = _evaluate(ale, x, v, rho, m, spacing, h_ratio, dt)
    _, (_, d_pl), _, _ = _evaluate(plain, x, v, rho, m, spacing, h_ratio, dt)
    # accelerations at the same density (dt = None: no density update, so the pressures agree)
    _, (_, a_ale), _, _ = _evaluate(ale, x, v, rho, m, spacing, h_ratio, None)
    _, (_, a_pl), _, _ = _evaluate(plain, x, v, rho, m, spacing, h_ratio, None)
    du, drho_ale, acc_ale = _reference(x, v, rho, m, h_ratio * spacing, h_ratio)
    assert np.abs(du).max() > 1e-3  # the jittered lattice gives a shift worth testing
    np.testing.assert_allclose(np.asarray(d_ale.shift), dt * du, rtol=1e-10, atol=1e-14)
    np.testing.assert_allclose(np.asarray(d_ale.density_rate - d_pl.density_rate), drho_ale, rtol=1e-9,
                               atol=1e-10 * np.abs(drho_ale).max())
    np.testing.assert_allclose(np.asarray(a_ale.acceleration - a_pl.acceleration), acc_ale, rtol=1e-9,
                               atol=1e-10 * np.abs(acc_ale).max())
    names = [s.describe() for s in ale.stages]
    assert names[0].startswith("transport[fluid]: ShiftingVelocity") and names[-1] == "ShiftDisplacement", names


def test_ale_corrections_are_exact_for_linear_fields():
    """On a lattice the shift is ~0; prescribe du through the aux field instead and check the corrections."""
    from jsph.physics.ale import ALEDensity, ALEVelocity
    from jsph.scheme import PairStage
    from jsph.scheme.stages import AbstractStage

    n_side, h_ratio = 16, 1.23
    dx = 1.0 / n_side
    x = lattice([0, 0], [1, 1], dx)
    grad_rho, grad_u = np.array([0.3, -0.2]), np.array([[0.5, -1.0], [2.0, 0.25]])
    rho = 1.0 + x @ grad_rho
    v = x @ grad_u.T
    m = rho * dx * dx  # V_j = dx^2: the lattice's own volumes
    du = np.stack([np.sin(3 * x[:, 0]), np.cos(2 * x[:, 1])], 1)
    box = Box([-1, -1], [2, 2])
    n = len(x)

    class SetShift(AbstractStage):
        value: jnp.ndarray

        def __call__(self, scheme, ctx, params):
            return ctx.replace(aux={**ctx.aux, SHIFT_VELOCITY: self.value})

    stages = (SetShift(jnp.asarray(du)), PairStage("density", (ALEDensity(),)), PairStage("forces", (ALEVelocity(),)))
    scheme = Scheme(box=box, layout=Layout.from_counts(n, 0), stages=stages)
    p = Particles.create(x, spacing=np.full(n, dx), density=rho, mass=m, velocity=v, h_ratio=h_ratio,
                         dtype=jnp.float64)
    params = Params.create(dim=2, h_ratio=h_ratio, c0=C0, rho0=1.0, dtype=jnp.float64)
    nbrs = AllPairs(box, kappa=2.0).allocate(p.position, p.h)
    _, d = scheme.rhs(p, nbrs, params, p.velocity, None)
    inner = np.all((x > 3 * dx) & (x < 1 - 3 * dx), axis=1)  # a full support (2h = 2.46 dx)
    i0 = np.flatnonzero(inner)[0]
    h = h_ratio * dx
    moment = -sum(np.outer(x[i0] - xj, _grad(x[i0] - xj, h)) * dx * dx for xj in x)
    np.testing.assert_allclose(moment, np.eye(2), atol=0.01)
    np.testing.assert_allclose(np.asarray(d.density_rate)[inner], (du @ moment @ grad_rho)[inner], rtol=1e-9,
                               atol=1e-9)
    np.testing.assert_allclose(np.asarray(d.acceleration)[inner], (du @ moment @ grad_u.T)[inner], rtol=1e-9,
                               atol=1e-9)


def test_step_moves_by_v_plus_du():
    x, v, rho, m, spacing = _periodic(n=10)
    h_ratio = 1.23
    box = Box([0, 0], [1, 1], periodic=(True, True))
    scheme = _scheme(len(x), box)
    p, _, params, _ = _evaluate(scheme, x, v, rho, m, spacing, h_ratio, 1e-3)
    search = AllPairs(box, kappa=2.0)
    from jsph.integrator import kick_drift_kick

    dt = 1e-3
    init, step = kick_drift_kick(scheme, search, dt)
    s0 = init(p, search.allocate(p.position, p.h), params)
    s1, _ = step(s0, params)
    # drift by dt v^{n+1/2}, then the shift dt du evaluated at the drifted positions
    x_half = np.mod(np.asarray(s0.particles.position) + dt * (np.asarray(s0.particles.velocity)
                                                               + 0.5 * dt * np.asarray(s0.acceleration)), 1.0)
    p_mid = Particles.create(x_half, spacing=spacing, density=rho, mass=m, velocity=v, h_ratio=h_ratio,
                             dtype=jnp.float64)
    nb = search.allocate(p_mid.position, p_mid.h)
    from jsph.physics.ale import ShiftingVelocity
    from jsph.scheme import PairStage

    probe = Scheme(box=box, layout=scheme.layout, stages=(PairStage("transport", (ShiftingVelocity(),)),))
    ctx_du = _shift_velocity(probe, p_mid, nb, params)
    moved = np.asarray(s1.particles.position) - x_half
    moved -= np.round(moved)
    np.testing.assert_allclose(moved, dt * ctx_du, rtol=1e-8, atol=1e-14)


def _shift_velocity(scheme, p, nbrs, params):
    """du of the particles ``p`` (the aux field of a transport-only scheme)."""
    from jsph.scheme.context import Context, Derivatives

    geom = {"fluid": scheme.geometry(p.position, p.h, nbrs, scheme.layout.rows("fluid"))}
    ctx = Context(particles=p, v=p.velocity, v_visc=p.velocity, wall_acceleration=jnp.zeros((0, 2)), dt=None,
                  geometry=geom, derivatives=Derivatives.zeros(p.n, 2, p.position.dtype))
    for s in scheme.stages:
        ctx = s(scheme, ctx, params)
    return np.asarray(ctx.aux[SHIFT_VELOCITY])


def test_consistent_shift_momentum_change_is_the_correction():
    """The ALE velocity correction (grad u) du is not a pair force, so total momentum changes; the change
    per step must equal dt sum_i m_i (grad u)_i du_i of the evaluation (nothing else breaks the
    antisymmetry): the pair terms' sum cancels to round-off (float64, periodic, no gravity)."""
    import jax

    from jsph.physics.ale import ALEVelocity

    jax.config.update("jax_enable_x64", True)
    x, v, rho, m, spacing = _periodic(n=14, jitter=0.15, seed=3)
    h_ratio = 1.23
    box = Box([0, 0], [1, 1], periodic=(True, True))
    scheme = _scheme(len(x), box)
    _, (_, d), _, _ = _evaluate(scheme, x, v, rho, m, spacing, h_ratio, None)
    total = (m[:, None] * np.asarray(d.acceleration)).sum(0)
    # the correction alone, from the NumPy loops
    _, _, acc_ale = _reference(x, v, rho, m, h_ratio * spacing, h_ratio)
    correction = (m[:, None] * acc_ale).sum(0)
    scale = np.abs(m[:, None] * np.asarray(d.acceleration)).sum(0).max()
    print(f"\nsum m a = {total}, sum m (grad u) du = {correction} (scale {scale:.3g})")
    assert np.abs(correction).max() > 1e-6 * scale  # the correction does change momentum (not vacuous)
    np.testing.assert_allclose(total, correction, rtol=0, atol=1e-12 * scale)
    assert ALEVelocity.is_force is False  # hence left out of the loads on rigid bodies
