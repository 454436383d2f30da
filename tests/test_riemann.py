"""The Riemann-based terms (``physics.riemann``, Zhang, Hu & Adams 2017) against a NumPy loop written from the
paper's interface states (U*, P* of the linearised Riemann problem with the low-dissipation limiter), and the
properties they must have: the acoustic limit, no dissipation for receding pairs, no diffusion of a hydrostatic
column, exact conservation of momentum by the pair sums, and the scene option. Float64; the tolerances are
round-off bounds (1e-10 relative) unless stated."""

from __future__ import annotations

import equinox as eqx
import jax.numpy as jnp
import numpy as np
import pytest
from test_physics_reference import _grad, _tait

from jsph import Layout, Scheme, wcsph_stages
from jsph.geometry import lattice
from jsph.neighbors import AllPairs
from jsph.params import Params
from jsph.physics.riemann import LIMITER_ETA, RiemannContinuity, RiemannPressureGradient
from jsph.space import Box
from jsph.state import FLUID, Particles

RHO0, C0, GAMMA = 1.0, 10.0, 7.0


def _cloud(n_side=9, seed=3, jitter=0.2, speed=2.0):
    """A jittered periodic unit square with variable spacing (so variable h), densities around rho0 and a
    random velocity field of order ``speed`` (some pairs closing faster than c0 / eta = 3.3, most slower)."""
    rng = np.random.default_rng(seed)
    dx = 1.0 / n_side
    x = np.mod(lattice([0, 0], [1, 1], dx) + rng.uniform(-jitter, jitter, (n_side**2, 2)) * dx, 1.0)
    spacing = dx * rng.uniform(0.95, 1.05, len(x))
    rho = RHO0 * (1 + 0.01 * rng.normal(size=len(x)))
    v = speed * rng.normal(size=x.shape)
    return x, spacing, rho, spacing**2 * rho, v


def _rhs(x, spacing, rho, m, v, gravity=(0.0, 0.0), periodic=(True, True), box=((0, 0), (1, 1))):
    n = len(x)
    bx = Box(*box, periodic=periodic)
    terms = (RiemannContinuity(), RiemannPressureGradient())
    scheme = Scheme(box=bx, layout=Layout.from_counts(n, 0), stages=wcsph_stages(terms, walls=False))
    params = Params.create(dim=2, c0=C0, rho0=RHO0, gamma=GAMMA, gravity=list(gravity), dtype=jnp.float64)
    p = Particles.create(x, spacing=spacing, density=rho, mass=m, velocity=v, kind=np.full(n, FLUID),
                         dtype=jnp.float64)
    nbrs = AllPairs(bx, kappa=2.0).allocate(p.position, p.h)
    p0, _ = scheme.rhs(p, nbrs, params, p.velocity, None)  # the EOS pressure, as a run's initialisation sets it
    p = eqx.tree_at(lambda q: q.pressure, p, p0.pressure)  # (the density stage reads the state's pressure)
    p2, d = scheme.rhs(p, nbrs, params, p.velocity, None)
    return np.asarray(d.density_rate), np.asarray(d.acceleration), np.asarray(p2.pressure), np.asarray(p2.h)


def _star_states(vi, vj, pi, pj, rhoi, rhoj, ci, cj, e):
    """The paper's interface states along e = (x_j - x_i)/r (left i, right j), written as in its sec. 3."""
    ul, ur = vi @ e, vj @ e
    rho_bar, c_bar = 0.5 * (rhoi + rhoj), 0.5 * (ci + cj)
    u_star = 0.5 * (ul + ur) + 0.5 * (pi - pj) / (rho_bar * c_bar)
    beta = min(LIMITER_ETA * max(ul - ur, 0.0), c_bar)
    p_star = 0.5 * (pi + pj) + 0.5 * rho_bar * beta * (ul - ur)
    v_star = u_star * e + (0.5 * (vi + vj) - 0.5 * (ul + ur) * e)
    return v_star, p_star


def test_riemann_terms_match_the_papers_interface_states():
    """d rho_i/dt = 2 rho_i sum_j V_j (v_i - v*) . grad_i W_ij and dv_i/dt = -2 sum_j m_j P* / (rho_i rho_j)
    grad_i W_ij (W at h_ij = (h_i + h_j)/2, minimum image), with v* and P* from ``_star_states``."""
    x, spacing, rho, m, v = _cloud()
    drho, acc, p, h = _rhs(x, spacing, rho, m, v)
    np.testing.assert_allclose(p, _tait(rho, RHO0, C0, GAMMA, 0.0), rtol=1e-13)
    c = C0 * (rho / RHO0) ** ((GAMMA - 1) / 2)
    ref_rho, ref_acc = np.zeros(len(x)), np.zeros_like(x)
    closing_fast = 0
    for i in range(len(x)):
        for j in range(len(x)):
            dd = x[i] - x[j]
            dd -= np.round(dd)
            r, hij = np.linalg.norm(dd), 0.5 * (h[i] + h[j])
            if j == i or r >= 2 * hij:
                continue
            e = -dd / r
            gw = _grad(dd, hij)
            v_star, p_star = _star_states(v[i], v[j], p[i], p[j], rho[i], rho[j], c[i], c[j], e)
            closing_fast += (v[i] - v[j]) @ e > 0.5 * (c[i] + c[j]) / LIMITER_ETA
            ref_rho[i] += 2 * rho[i] * m[j] / rho[j] * (v[i] - v_star) @ gw
            ref_acc[i] -= 2 * m[j] * p_star / (rho[i] * rho[j]) * gw
    assert closing_fast > 0  # both branches of the limiter are exercised
    np.testing.assert_allclose(drho, ref_rho, rtol=1e-10, atol=1e-12 * np.abs(ref_rho).max())
    np.testing.assert_allclose(acc, ref_acc, rtol=1e-10, atol=1e-12 * np.abs(ref_acc).max())


def test_acoustic_limit_and_receding_pairs():
    """Two particles: closing at >= c / eta the pair pressure is the acoustic solution p_bar + rho c dU / 2 (the
    full linearised Riemann solver); receding, no dissipation at all (P* = p_bar); in between the limiter's
    linear ramp. Checked through the acceleration, which is -2 m P* / rho^2 grad W."""
    box = ((-1, -1), (1, 1))
    x = np.array([[0.0, 0.0], [0.1, 0.0]])
    spacing = np.full(2, 0.1)
    rho = np.full(2, RHO0)
    m = spacing**2 * rho
    gw = _grad(x[0] - x[1], 1.23 * 0.1)
    for du, factor in ((5.0, 1.0), (-5.0, 0.0), (1.0, LIMITER_ETA * 1.0 / C0)):
        v = np.array([[du / 2, 0.0], [-du / 2, 0.0]])  # du > 0: closing
        _, acc, p, _ = _rhs(x, spacing, rho, m, v, periodic=(False, False), box=box)
        p_star = -acc[0, 0] * RHO0**2 / (2 * m[1] * gw[0])
        np.testing.assert_allclose(p_star, 0.5 * RHO0 * C0 * du * factor if du > 0 else 0.0, atol=1e-12)
        np.testing.assert_allclose(acc[1], -acc[0], rtol=1e-13)  # equal masses: antisymmetric


def test_momentum_is_conserved_and_a_fluid_at_rest_stays():
    """sum_i m_i dv_i/dt = 0 to round-off on the disordered periodic set (the pair values are antisymmetric);
    a uniform density at rest has no density rate and, on the disordered set, only the seed's symmetric-form
    pressure error (no dissipation)."""
    x, spacing, rho, m, v = _cloud()
    _, acc, _, _ = _rhs(x, spacing, rho, m, v)
    total = (m[:, None] * acc).sum(axis=0)
    assert np.abs(total).max() < 1e-12 * np.abs(m[:, None] * acc).sum(), total
    drho, _, _, _ = _rhs(x, spacing, np.full(len(x), RHO0), spacing**2 * RHO0, np.zeros_like(x))
    assert np.all(drho == 0.0)


def test_hydrostatic_column_is_not_diffused():
    """A layer periodic in x with free surfaces at the top and bottom, at rest, in the exact Tait column of
    gravity g (dp/dy = -rho g: rho^(gamma-1) = rho0^(gamma-1) (1 + (gamma-1) g (y_top - y) / c0^2)). The pair
    pressure jump is then rho_bar g . x_ij up to the trapezoid rule's O(dy^3) error, so the Riemann diffusion,
    taken relative to hydrostatics, vanishes to that order even at the surfaces, where the one-sided
    neighbourhood gives the uncorrected diffusion its largest value. Bound: 1e-4 of the uncorrected diffusion
    (the trapezoid remainder dy^2 rho'' / (12 rho) is ~1e-7 here)."""
    dx, g, y_top = 0.05, 1.0, 0.75
    xs = lattice([0, 0.25], [1, y_top], dx)
    rho = RHO0 * (1 + (GAMMA - 1) * g * (y_top - xs[:, 1]) / C0**2) ** (1 / (GAMMA - 1))
    m = dx**2 * rho
    spacing = np.full(len(xs), dx)
    box = ((0, 0), (1, 1))
    drho_g, _, _, _ = _rhs(xs, spacing, rho, m, np.zeros_like(xs), gravity=(0.0, -g), periodic=(True, False), box=box)
    drho_0, _, _, _ = _rhs(xs, spacing, rho, m, np.zeros_like(xs), gravity=(0.0, 0.0), periodic=(True, False), box=box)
    ratio = np.abs(drho_g).max() / np.abs(drho_0).max()
    print(f"\nhydrostatic diffusion with / without the reference: {ratio:.3g}")
    assert np.abs(drho_0).max() > 0  # the uncorrected diffusion is there (at the surfaces)
    assert ratio < 1e-4


def test_dam_break_scheme_option():
    """``--set scheme=riemann`` builds the two Riemann terms (no delta-SPH, no artificial viscosity); a changed
    alpha or delta with it is a one-line error naming the parameter."""
    import jsph
    from jsph.checks import ValidationError

    sc = jsph.make_scene("dam_break", dx=0.05715 / 8, scheme="riemann")
    names = [t.name for t in sc.scheme.terms()]
    assert names == ["RiemannContinuity", "RiemannPressureGradient"]
    for name in ("alpha", "delta"):
        with pytest.raises(ValidationError, match=f"^{name}: not used with scheme=riemann"):
            jsph.make_scene("dam_break", dx=0.05715 / 8, scheme="riemann", **{name: 0.05})
    with pytest.raises(ValidationError, match="scheme"):
        jsph.make_scene("dam_break", dx=0.05715 / 8, scheme="godunov")


def test_gradient_through_the_riemann_terms_matches_finite_differences():
    """d/d(c0) and d/d(velocity scale) of a scalar of one right-hand side (sum of a^2 + (d rho/dt)^2) by jax.grad
    against central differences (float64, step 1e-6 relative): the limiter's min/max and the |grad W| quotient
    differentiate cleanly away from their kinks (the cloud's pairs sit away from them). Tolerance 1e-6 relative:
    the FD truncation error at this step."""
    import jax

    x, spacing, rho, m, v = _cloud()
    n = len(x)
    bx = Box((0, 0), (1, 1), periodic=(True, True))
    scheme = Scheme(box=bx, layout=Layout.from_counts(n, 0),
                    stages=wcsph_stages((RiemannContinuity(), RiemannPressureGradient()), walls=False))
    p = Particles.create(x, spacing=spacing, density=rho, mass=m, velocity=v, kind=np.full(n, FLUID), dtype=jnp.float64)
    nbrs = AllPairs(bx, kappa=2.0).allocate(p.position, p.h)

    def loss(c0, scale):
        params = Params.create(dim=2, c0=c0, rho0=RHO0, gamma=GAMMA, dtype=jnp.float64)
        q, _ = scheme.rhs(p, nbrs, params, p.velocity, None)
        q = eqx.tree_at(lambda s: s.pressure, p, q.pressure)
        _, d = scheme.rhs(q, nbrs, params, scale * q.velocity, None)
        return jnp.sum(d.acceleration**2) + jnp.sum(d.density_rate**2)

    grad = jax.grad(loss, argnums=(0, 1))(C0, 1.0)
    for k, (args_p, args_m, step) in enumerate((((C0 * (1 + 1e-6), 1.0), (C0 * (1 - 1e-6), 1.0), 2e-6 * C0),
                                                ((C0, 1 + 1e-6), (C0, 1 - 1e-6), 2e-6))):
        fd = (loss(*args_p) - loss(*args_m)) / step
        np.testing.assert_allclose(float(grad[k]), float(fd), rtol=1e-6)


def test_resolved_case_files_rerun_with_their_scheme(capsys):
    """A resolved case file of the Riemann default carries alpha / delta at their defaults: it reruns (only a
    changed value is refused). A resolved file without the ``scheme`` option was written before it existed, when
    the dam break ran the standard scheme: ``scene_from_case`` fills in the option's legacy value and says so.
    A hand-written case (no [case] section) gets today's default."""
    import jsph
    from jsph.checks import ValidationError
    from jsph.cli import scene_from_case
    from jsph.io.case import case_from_scene, parse_case, to_toml

    dx = 0.05715 / 8
    names = lambda sc: [t.name for t in sc.scheme.terms()]  # noqa: E731
    riemann = jsph.make_scene("dam_break", dx=dx)
    case = parse_case(to_toml(case_from_scene(riemann)))
    assert case["options"]["alpha"] == 0.02 and case["options"]["scheme"] == "riemann"
    assert names(scene_from_case(case)) == names(riemann) == ["RiemannContinuity", "RiemannPressureGradient"]
    old = parse_case(to_toml(case_from_scene(jsph.make_scene("dam_break", dx=dx, scheme="standard"))))
    del old["options"]["scheme"]  # as written before session 17
    rebuilt = scene_from_case(old)
    assert "ArtificialViscosity" in names(rebuilt) and float(rebuilt.params.alpha) == pytest.approx(0.02)
    assert "scheme: not in this case file" in capsys.readouterr().out
    hand = {"scene": {"name": "dam_break"}, "options": {"dx": dx}, "params": {}, "output": {}}
    assert names(scene_from_case(hand)) == names(riemann)
    with pytest.raises(ValidationError, match="^alpha: not used with scheme=riemann"):
        jsph.make_scene("dam_break", dx=dx, alpha=0.05)
