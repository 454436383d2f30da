"""The stages of a scheme, run in order by ``Scheme.rhs`` (PySPH's Groups).

PairStage         one neighbour gather for a group of pair terms acting on the same rows
DensityUpdate     rho^{n+1} = rho^n + dt D on the fluid rows (the KDK density step; skipped at init)
EquationOfState   p = EOS(rho) on the fluid rows, per material
WallBoundary      Adami, Hu & Adams (2012) pressure, density and ghost velocity of wall/body rows
BodyLoads         force of the fluid on every body particle (the reaction of the momentum terms)
BodyForce         + g on the fluid acceleration
VelocityDamping   - rate v on the fluid acceleration (the relaxation of a quiet start, ``run/settle.py``)
ShiftDisplacement shift = dt du (the consistent-shifting transport velocity, ``physics/ale.py``)
FreeSurfaceShift  du after the free-surface rule of delta+-SPH (``physics/free_surface.py``)
GradientCorrection  L_i = M_i^-1 (inside the fluid) for the corrected pressure gradient
ViscousCorrection   s_i = d / tr B_i (inside the fluid) for the Laplacian-corrected viscosity
"""

from __future__ import annotations

import abc
from typing import ClassVar

import equinox as eqx
import jax.numpy as jnp

from ..physics.ale import SHIFT_VELOCITY
from ..physics.free_surface import (GRADIENT_CORRECTION, KERNEL_GRADIENT, SURFACE_MOMENT, free_surface_shift,
                                    gradient_correction)
from ..physics.pairs import pair_sum
from ..physics.term import AbstractTerm, total
from ..physics.viscous_correction import LAPLACIAN_MOMENT, VISCOUS_CORRECTION, viscous_correction
from ..physics.walls import (WALL_PHASE, WALL_PUSH_AXES, phase_wall_pressure, phase_wall_sums, phase_wall_view,
                             side_wall_axes, wall_state, wall_sums)
from .context import DERIVATIVE_FIELDS, Context


class AbstractStage(eqx.Module):
    """One step of a right-hand-side evaluation: ``stage(scheme, ctx, params) -> ctx``; ``sets``: the
    Derivatives fields it writes itself (beyond those of its pair terms; ``Scheme.produces``)."""

    sets: ClassVar[tuple[str, ...]] = ()

    @abc.abstractmethod
    def __call__(self, scheme, ctx: Context, params) -> Context:
        ...

    def geometry_rows(self) -> tuple[str, ...]:
        """Row blocks whose pair geometry this stage reads."""
        return ()

    def describe(self) -> str:
        return type(self).__name__


class PairStage(AbstractStage):
    """Sum the pair terms ``terms`` over the neighbours of ``rows`` with ONE gather.

    Terms producing a ``Derivatives`` field add to it (fluid rows only); any other ``produces`` name
    becomes an auxiliary field [N, ...] (zero outside ``rows``) that later stages see as
    ``ParticleView.aux[name]`` (e.g. normal -> curvature -> surface tension).
    """

    name: str = eqx.field(static=True)
    terms: tuple[AbstractTerm, ...]
    rows: str = eqx.field(static=True, default="fluid")

    def __check_init__(self):
        for t in self.terms:
            if not isinstance(t, AbstractTerm):
                raise ValueError(f"stage {self.name!r}: terms must be AbstractTerm instances, got {t!r}")
            if t.produces in DERIVATIVE_FIELDS and self.rows != "fluid":
                raise ValueError(f"stage {self.name!r}: {t.name} produces {t.produces}, which is defined on "
                                 f"fluid rows only; rows must be 'fluid', got {self.rows!r}")

    def geometry_rows(self):
        return (self.rows,) if self.terms else ()

    def describe(self) -> str:
        return f"{self.name}[{self.rows}]: " + ", ".join(t.name for t in self.terms)

    def _groups(self) -> list[tuple[str, int | None]]:
        """Output groups: one per produced name, except terms with a row scale get their own."""
        keys = []
        for i, t in enumerate(self.terms):
            key = (t.produces, i if _has_row_scale(t) else None)
            if key not in keys:
                keys.append(key)
        return keys

    def __call__(self, scheme, ctx: Context, params) -> Context:
        if not self.terms:
            return ctx
        rows = scheme.layout.rows(self.rows)
        view = scheme.view(ctx, params)
        geom = ctx.geometry[self.rows]
        pi = view.rows(rows)
        groups = self._groups()

        # terms that see wall rows (neighbours "all") see them as their row's phase; the others never do
        phase_walls = (WALL_PHASE in ctx.aux and self.rows == "fluid"
                       and any(t.neighbours == "all" for t in self.terms))

        def per_pair(a, b, g):
            if phase_walls:  # a wall row as the fluid row's phase sees it
                b = phase_wall_view(a, b, params)
            vals = {k: [] for k in groups}
            for i, t in enumerate(self.terms):
                vals[(t.produces, i if _has_row_scale(t) else None)].append(t.masked_pair(a, b, g, params))
            return [total(vals[k]) for k in groups]

        sums = pair_sum(per_pair, pi, view.pad(), geom)
        derivatives, aux = ctx.derivatives, dict(ctx.aux)
        for (name, i), s in zip(groups, sums):
            if i is not None:
                dt = jnp.zeros((), s.dtype) if ctx.dt is None else ctx.dt
                scale = self.terms[i].row_scale(pi, params, dt)
                s = s * scale.reshape(scale.shape + (1,) * (s.ndim - scale.ndim))
            if name in DERIVATIVE_FIELDS:
                derivatives = derivatives.add(name, s)
            else:
                base = aux.get(name, jnp.zeros((view.rho.shape[0],) + s.shape[1:], s.dtype))
                aux[name] = base.at[rows].add(s)
        return ctx.replace(derivatives=derivatives, aux=aux)


def _has_row_scale(term: AbstractTerm) -> bool:
    return type(term).row_scale is not AbstractTerm.row_scale


class DensityUpdate(AbstractStage):
    """rho_f += dt * density_rate (fluid rows); nothing at initialisation (dt is None)."""

    def __call__(self, scheme, ctx: Context, params) -> Context:
        if ctx.dt is None:
            return ctx
        p = ctx.particles
        rho = p.density.at[scheme.layout.fluid].add(ctx.dt * ctx.derivatives.density_rate)
        return ctx.replace(particles=eqx.tree_at(lambda q: q.density, p, rho))


class EquationOfState(AbstractStage):
    """p_f = EOS(rho_f) per material (``Scheme.eos``; Tait by default)."""

    def __call__(self, scheme, ctx: Context, params) -> Context:
        p = ctx.particles
        f = scheme.layout.fluid
        pressure = p.pressure.at[f].set(scheme.fluid_pressure(p.density[f], p.material[f], params))
        return ctx.replace(particles=eqx.tree_at(lambda q: q.pressure, p, pressure))


class WallBoundary(AbstractStage):
    """Generalised wall BC (Adami, Hu & Adams 2012, eqs. 22-28) for wall and body rows:
    p_w from the fluid neighbours with (g - a_w), rho_w = EOS^-1(p_w), ghost velocity for viscosity
    (``Scheme.wall_bc``: no-slip 2 v_w - vtilde, free-slip v_w).

    ``free_slip``: ((axis, lo, hi), ...) wall regions that are free-slip whatever ``Scheme.wall_bc`` says:
    wall rows with x_axis < lo or x_axis > hi (the side walls of a tank whose inner box spans [lo, hi] on
    that axis, their corner blocks included) show the viscous terms the fluid's own average velocity
    vtilde, so no shear stress acts on the fluid there (Hysing et al. 2009's free-slip side walls).

    ``inner``: the tank's inner box (lo, hi) (with ``free_slip``): the side-wall rows (outside it on a
    free-slip axis; ``physics.walls.side_wall_axes`` for the corner blocks) then push the fluid with their
    uniform-pressure part along that axis alone: aux ``wall_push_axes``, read by the pressure terms
    (``physics.walls.push_axes``), so no lattice push acts along the free-slip walls.

    ``per_phase``: the wall state per neighbouring phase as well (aux ``wall_phase``, ``physics/walls.py``):
    a fluid row of material m then sees each wall row as a particle of phase m (``PairStage``). Not for body
    rows with ``BodyLoads``: the bodies' reaction is summed from the body rows' side, which does not see it."""

    free_slip: tuple = eqx.field(static=True, default=())
    inner: tuple = eqx.field(static=True, default=())
    per_phase: bool = eqx.field(static=True, default=False)

    def __check_init__(self):
        for region in self.free_slip:
            if len(region) != 3 or not float(region[1]) < float(region[2]):
                raise ValueError(f"free_slip: expected (axis, lo, hi) triples with lo < hi, got {region!r}")
        if self.inner and (len(self.inner) != 2 or len(self.inner[0]) != len(self.inner[1])
                           or not all(float(a) < float(b) for a, b in zip(*self.inner))):
            raise ValueError(f"inner: expected the inner box (lo, hi) with lo < hi on every axis, got {self.inner!r}")

    def geometry_rows(self):
        return ("boundary",)

    def describe(self) -> str:
        opts = ([f"free_slip={list(self.free_slip)}", f"normal push: {bool(self.inner)}"] if self.free_slip else [])
        opts += ["per phase"] if self.per_phase else []
        return "WallBoundary" + (f"({', '.join(opts)})" if opts else "")

    def _slip_rows(self, x):
        """[n_rows] bool: rows in a free-slip side region (outside [lo, hi] on its axis)."""
        slip = jnp.zeros(x.shape[0], bool)
        for axis, lo, hi in self.free_slip:
            slip = slip | (x[:, axis] < lo) | (x[:, axis] > hi)
        return slip

    def __call__(self, scheme, ctx: Context, params) -> Context:
        lay = scheme.layout
        rows = lay.boundary
        if rows.stop == rows.start:
            return ctx
        p = ctx.particles
        view = scheme.view(ctx, params)
        geom = ctx.geometry["boundary"]
        if self.per_phase:  # one pass: the sums per phase of the neighbour, added up for the one state
            n_mat = params.rho0.shape[0]
            phase_sums = pair_sum(lambda a, b, g: phase_wall_sums(a, b, g, n_mat), view.rows(rows), view.pad(),
                                  geom)
            sums = (*(jnp.sum(s, axis=1) for s in phase_sums[:3]), phase_sums[3])
        else:
            sums = pair_sum(wall_sums, view.rows(rows), view.pad(), geom)
        mat = p.material[rows]
        p_b = params.background_pressure[mat]
        p_w, v_ghost = wall_state(sums, params.gravity, ctx.wall_acceleration, ctx.v[rows],
                                  scheme.wall_bc.value == "no_slip", p_b)
        if self.free_slip:  # side walls without shear: the ghost velocity is the fluid's own average
            sw, svw = sums[0], sums[3]
            vtilde = jnp.where((sw > 0)[:, None], svw / jnp.where(sw > 0, sw, 1.0)[:, None], ctx.v[rows])
            v_ghost = jnp.where(self._slip_rows(p.position[rows])[:, None], vtilde, v_ghost)
        rho_w = scheme.eos.density(p_w, params.rho0[mat], params.c0[mat], params.gamma[mat], p_b)
        p = eqx.tree_at(lambda q: (q.density, q.pressure), p,
                        (p.density.at[rows].set(rho_w), p.pressure.at[rows].set(p_w)))
        aux = ctx.aux
        if self.free_slip and self.inner:
            aux = {**aux, WALL_PUSH_AXES: side_wall_axes(p.position, lay.n_fluid, self.free_slip, self.inner)}
        if self.per_phase:
            aux = {**aux, WALL_PHASE: self._phase_table(scheme, phase_sums, ctx, params, rows, p_w)}
        return ctx.replace(particles=p, v_visc=ctx.v.at[rows].set(v_ghost), aux=aux)

    def _phase_table(self, scheme, phase_sums, ctx, params, rows, p_w):
        """[N, M, 3] (rho_w^m, p_w^m, c_w^m) on the wall/body rows, zero on the fluid rows (the pair terms derive
        the mass rho0_m V_w from them, ``physics.walls.phase_wall_view``)."""
        p_m = phase_wall_pressure(phase_sums[:3], params.gravity, ctx.wall_acceleration, p_w)  # [n_rows, M]
        rho_m = scheme.eos.density(p_m, params.rho0, params.c0, params.gamma, params.background_pressure)
        c_m = scheme.sound_speed(rho_m, jnp.arange(params.rho0.shape[0]), params)
        table = jnp.stack([rho_m, p_m, c_m], axis=-1)
        return jnp.zeros((scheme.layout.n,) + table.shape[1:], table.dtype).at[rows].set(table)


class BodyLoads(AbstractStage):
    """Force of the fluid on each body particle j, from the SAME momentum pair terms that act on the fluid:

        F_j = m_j sum_{i fluid} a_ji = - sum_{i fluid} m_i a_ij

    Every momentum term is symmetric under i <-> j apart from the mass factor (pressure: Shi et al. 2017,
    viscosities: Monaghan 1992, Morris et al. 1997; the wall pressure, density and ghost velocity of j
    are those the fluid sees), so the force on the body is exactly opposite to the force the body
    exerts on the fluid and fluid + bodies conserve momentum. Evaluated on the body rows' own
    neighbour lists (few rows), into ``Derivatives.body_force`` [n_body, d]. Only terms whose neighbours
    are "all" act between fluid and bodies (a "fluid"/"same_material" term never sees a body, so it has
    no reaction on one): the others are left out here."""

    terms: tuple[AbstractTerm, ...]

    def __check_init__(self):
        for t in self.terms:
            if t.neighbours != "all":
                raise ValueError(f"body_loads: {t.name} acts on fluid neighbours only ({t.neighbours!r}): it "
                                 "exerts no force on a body; leave it out of BodyLoads")

    def geometry_rows(self):
        return ("bodies",)

    def describe(self) -> str:
        return "body_loads[bodies]: " + ", ".join(t.name for t in self.terms)

    def __call__(self, scheme, ctx: Context, params) -> Context:
        rows = scheme.layout.bodies
        if rows.stop == rows.start or not self.terms:
            return ctx
        view = scheme.view(ctx, params)
        geom = ctx.geometry["bodies"]
        pi = view.rows(rows)

        def per_pair(a, b, g):
            return b.fluid * total([t.pair(a, b, g, params) for t in self.terms])

        force = pi.m[:, None] * pair_sum(per_pair, pi, view.pad(), geom)
        return ctx.replace(derivatives=eqx.tree_at(lambda d: d.body_force, ctx.derivatives, force))


class BodyForce(AbstractStage):
    """dv/dt += g on the fluid rows (``params.gravity``)."""

    def __call__(self, scheme, ctx: Context, params) -> Context:
        return ctx.replace(derivatives=ctx.derivatives.add("acceleration", params.gravity))


class VelocityDamping(AbstractStage):
    """dv/dt -= rate v on the fluid rows (v: the KDK half-step velocity the pair terms see).

    Not physics: the relaxation force of a quiet start (``run.settle``), which damps the fluid onto the
    discrete equilibrium of the scheme (dynamic relaxation, e.g. Otter 1966; the damped start of
    DualSPHysics). ``rate`` [1/s] is static."""

    rate: float = eqx.field(static=True)

    def __call__(self, scheme, ctx: Context, params) -> Context:
        v = ctx.v[scheme.layout.fluid]
        return ctx.replace(derivatives=ctx.derivatives.add("acceleration", -self.rate * v))


class FreeSurfaceShift(AbstractStage):
    """du_i (aux ``shift_velocity``) of the fluid rows after the free-surface rule of Sun et al. (2017): zero on
    splashes, tangential in the surface layers (``physics/free_surface.py``; reads the transport stage's
    ``surface_moment`` and ``kernel_gradient``)."""

    def __call__(self, scheme, ctx: Context, params) -> Context:
        f = scheme.layout.fluid
        du = ctx.aux[SHIFT_VELOCITY]
        new, _ = free_surface_shift(du[f], ctx.aux[SURFACE_MOMENT][f], ctx.aux[KERNEL_GRADIENT][f])
        return ctx.replace(aux={**ctx.aux, SHIFT_VELOCITY: du.at[f].set(new)})


class GradientCorrection(AbstractStage):
    """aux ``gradient_correction`` [N, d, d] = L_i from the ``surface_moment`` of an earlier stage
    (``physics.free_surface.gradient_correction``: M_i^-1 inside the fluid, I elsewhere)."""

    def __call__(self, scheme, ctx: Context, params) -> Context:
        return ctx.replace(aux={**ctx.aux, GRADIENT_CORRECTION: gradient_correction(ctx.aux[SURFACE_MOMENT])})


class ViscousCorrection(AbstractStage):
    """aux ``viscous_correction`` [N] = s_i from the ``laplacian_moment`` and ``surface_moment`` of an earlier
    stage (``physics.viscous_correction``: d / tr B_i inside the fluid, 1 elsewhere)."""

    def __call__(self, scheme, ctx: Context, params) -> Context:
        s = viscous_correction(ctx.aux[LAPLACIAN_MOMENT], ctx.aux[SURFACE_MOMENT])
        return ctx.replace(aux={**ctx.aux, VISCOUS_CORRECTION: s})


class ShiftDisplacement(AbstractStage):
    """Derivatives.shift = dt du_i on the fluid rows: the step's displacement by the transport velocity du
    (aux ``shift_velocity`` of ``physics.ale.ShiftingVelocity``), applied by the integrator after the step;
    zero at initialisation (dt is None)."""

    sets: ClassVar[tuple[str, ...]] = ("shift",)

    def __call__(self, scheme, ctx: Context, params) -> Context:
        if ctx.dt is None:
            return ctx
        du = ctx.aux[SHIFT_VELOCITY][scheme.layout.fluid]
        return ctx.replace(derivatives=ctx.derivatives.add("shift", ctx.dt * du))
