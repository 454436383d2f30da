"""A scheme: the ordered stages of one right-hand-side evaluation, and the models they share.

    scheme = Scheme(box=box, layout=layout, stages=wcsph_stages(terms), kernel=CubicSpline())
    particles, d = scheme.rhs(particles, nbrs, params, velocity, dt)    # d: Derivatives

``stages`` is the only place the order lives (PySPH's Groups, diffrax's MultiTerm); the standard
weakly-compressible order is ``scheme.wcsph.wcsph_stages``. The scheme also owns the models every
stage shares: the kernel, the EOS, the smoothing-length mode, the pair average of h and the wall
velocity condition. Everything here is static configuration (hashable): changing it recompiles.
"""

from __future__ import annotations

import equinox as eqx
import jax.numpy as jnp

from ..kernels import AbstractKernel, CubicSpline
from ..layout import Layout
from ..params import Params
from ..physics.eos import Tait
from ..physics.modes import HAverage, HMode, WallBC
from ..physics.pairs import PairGeometry, pair_geometry
from ..physics.smoothing_length import h_ratio_field, smoothing_length
from ..physics.view import ParticleView
from ..space import Box
from ..state import Particles
from .context import Context, Derivatives
from .stages import AbstractStage


class Scheme(eqx.Module):
    """box, layout (row blocks), stages (ordered), kernel, eos, h_mode, h_average, wall_bc."""

    box: Box
    layout: Layout
    stages: tuple[AbstractStage, ...]
    kernel: AbstractKernel = CubicSpline()
    eos: Tait = Tait()
    h_mode: HMode = eqx.field(static=True, default=HMode.FIXED, converter=lambda v: HMode.parse(v, "h_mode"))
    h_average: HAverage = eqx.field(static=True, default=HAverage.MEAN,
                                    converter=lambda v: HAverage.parse(v, "h_average"))
    wall_bc: WallBC = eqx.field(static=True, default=WallBC.NO_SLIP, converter=lambda v: WallBC.parse(v, "wall_bc"))

    def __check_init__(self):
        for s in self.stages:
            if not isinstance(s, AbstractStage):
                raise ValueError(f"stages: expected AbstractStage instances, got {s!r}")

    # --- shape of the problem ----------------------------------------------------------------
    @property
    def dim(self) -> int:
        return self.box.dim

    @property
    def n_fluid(self) -> int:
        return self.layout.n_fluid

    @property
    def n_wall(self) -> int:
        return self.layout.n_wall

    @property
    def pair_h(self) -> str:
        """Neighbour criterion matching the kernel average: support of W_ij."""
        return "mean" if self.h_average is HAverage.MEAN else "max"

    def terms(self) -> list:
        """Every pair term of every stage, in order."""
        return [t for s in self.stages for t in getattr(s, "terms", ())]

    def produces(self, name: str) -> bool:
        """True if some term or stage produces ``name`` (e.g. 'shift', 'energy_rate')."""
        return (any(t.produces == name for t in self.terms())
                or any(name in s.sets for s in self.stages))

    def describe(self) -> list[str]:
        """One line per stage (``jsph options``, HDF5 attrs)."""
        return [s.describe() for s in self.stages]

    # --- per-particle models ------------------------------------------------------------------
    def smoothing_length(self, p: Particles, params: Params):
        return smoothing_length(self.h_mode, p.spacing, p.mass, p.density, params.h_ratio, self.n_fluid, self.dim)

    def fluid_pressure(self, rho, material, params: Params):
        return self.eos.pressure(rho, params.rho0[material], params.c0[material], params.gamma[material],
                                 params.background_pressure[material])

    def sound_speed(self, rho, material, params: Params):
        return self.eos.sound_speed(rho, params.rho0[material], params.c0[material], params.gamma[material])

    def view(self, ctx: Context, params: Params) -> ParticleView:
        p = ctx.particles
        mat = p.material
        ratio = h_ratio_field(params.h_ratio, p.spacing, self.n_fluid)
        w_dx = self.kernel.w(p.h / ratio, p.h, self.dim)
        return ParticleView(rho=p.density, p=p.pressure, v=ctx.v, v_visc=ctx.v_visc, m=p.mass,
                            c=self.sound_speed(p.density, mat, params), mu=params.viscosity[mat],
                            rho0=params.rho0[mat], fluid=p.is_fluid.astype(ctx.v.dtype), material=mat, h=p.h,
                            w_dx=w_dx, aux=ctx.aux)

    def geometry(self, position, h, nbrs, rows: slice) -> PairGeometry:
        """Pair geometry of ``rows`` from the NeighborList ``nbrs`` (both tiers) or an [N, K] index matrix."""
        return pair_geometry(self.kernel, self.box, position, h, getattr(nbrs, "idx", nbrs), start=rows.start,
                             stop=rows.stop, h_average=self.h_average, tail_row=getattr(nbrs, "tail_row", None),
                             tail_idx=getattr(nbrs, "tail_idx", None))

    # --- one evaluation -----------------------------------------------------------------------
    def rhs(self, p: Particles, nbrs, params: Params, v, dt=None, wall_acceleration=None):
        """Run the stages at positions ``p.position`` with velocity ``v`` [N, d].

        Returns (particles with the density/pressure the stages set, Derivatives of the fluid rows).
        ``dt``: the step of the density update (None: initialisation, density left as is).
        ``wall_acceleration`` [n_boundary, d]: the walls' and bodies' own acceleration (default 0).
        """
        lay = self.layout
        needed = sorted({r for s in self.stages for r in s.geometry_rows()})
        geometry = {r: self.geometry(p.position, p.h, nbrs, lay.rows(r)) for r in needed}
        nb = lay.n - lay.n_fluid
        if wall_acceleration is None:
            wall_acceleration = jnp.zeros((nb, self.dim), v.dtype)
        ctx = Context(particles=p, v=v, v_visc=v, wall_acceleration=wall_acceleration, dt=dt, geometry=geometry,
                      derivatives=Derivatives.zeros(lay.n_fluid, self.dim, v.dtype, lay.n_body))
        for stage in self.stages:
            ctx = stage(self, ctx, params)
        return ctx.particles, ctx.derivatives
