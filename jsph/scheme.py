"""The weakly-compressible SPH scheme: which terms, and the order of the stages, in one place.

Stage order of one right-hand-side evaluation (Shi et al. 2017 equations with variable h):
  1. smoothing length h (``h_mode``)               -> physics/smoothing_length.py
  2. pair geometry x_ij, r_ij, h_ij, W_ij, grad W   -> physics/pairs.py (shared by all terms)
  3. continuity (+ delta-SPH diffusion) on fluid     -> physics/continuity.py, density_diffusion.py
  4. density update, Tait EOS                       -> physics/eos.py
  5. wall extrapolation (Adami et al. 2012)          -> physics/walls.py
  6. momentum: pressure + artificial + laminar viscosity + gravity -> pressure.py, viscosity.py
  7. energy equation (only if ``energy``)            -> physics/energy.py
Particles are ordered [fluid | walls | bodies]: n_fluid and n_wall are static, so each pass
runs over the rows that need it only.
"""

from __future__ import annotations

import equinox as eqx
import jax.numpy as jnp

from .kernels import AbstractKernel, CubicSpline
from .params import Params
from .physics.continuity import continuity
from .physics.density_diffusion import density_diffusion
from .physics.energy import energy_rate
from .physics.eos import Tait
from .physics.pairs import PairGeometry, gather, pair_geometry, pair_sum
from .physics.pressure import pressure_acceleration
from .physics.shifting import shifting_sum
from .physics.smoothing_length import H_MODES, h_ratio_field, smoothing_length
from .physics.view import ParticleView
from .physics.viscosity import artificial_viscosity, laminar_viscosity
from .physics.walls import wall_state, wall_sums
from .space import Box
from .state import Particles


class WCSPH(eqx.Module):
    """Static configuration of the scheme (hashable; changing it recompiles)."""

    box: Box
    n_fluid: int = eqx.field(static=True)
    n_wall: int = eqx.field(static=True)
    kernel: AbstractKernel = CubicSpline()
    eos: Tait = Tait()
    artificial_viscosity: bool = eqx.field(static=True, default=True)
    laminar_viscosity: bool = eqx.field(static=True, default=False)
    density_diffusion: bool = eqx.field(static=True, default=False)
    energy: bool = eqx.field(static=True, default=False)
    shifting: bool = eqx.field(static=True, default=False)
    wall_bc: str = eqx.field(static=True, default="no_slip")
    h_mode: str = eqx.field(static=True, default="fixed")
    h_average: str = eqx.field(static=True, default="mean")

    def __check_init__(self):
        if self.h_mode not in H_MODES:
            raise ValueError(f"h_mode: must be one of {H_MODES}, got {self.h_mode!r}")
        if self.h_average not in ("mean", "kernel"):
            raise ValueError(f"h_average: must be 'mean' or 'kernel', got {self.h_average!r}")
        if self.wall_bc not in ("no_slip", "free_slip"):
            raise ValueError(f"wall_bc: must be 'no_slip' or 'free_slip', got {self.wall_bc!r}")

    @property
    def dim(self) -> int:
        return self.box.dim

    @property
    def pair_h(self) -> str:
        """Neighbour criterion matching the kernel average: support of W_ij."""
        return "mean" if self.h_average == "mean" else "max"

    # --- stage 1 ---------------------------------------------------------------------------
    def smoothing_length(self, p: Particles, params: Params):
        return smoothing_length(self.h_mode, p.spacing, p.mass, p.density, params.h_ratio, self.n_fluid, self.dim)

    # --- helpers ---------------------------------------------------------------------------
    def fluid_pressure(self, rho, material, params: Params):
        return self.eos.pressure(rho, params.rho0[material], params.c0[material], params.gamma[material],
                                 params.background_pressure[material])

    def view(self, p: Particles, params: Params, pressure, v, v_visc) -> ParticleView:
        mat = p.material
        c = self.eos.sound_speed(p.density, params.rho0[mat], params.c0[mat], params.gamma[mat])
        return ParticleView(rho=p.density, p=pressure, v=v, v_visc=v_visc, m=p.mass, c=c,
                            mu=params.viscosity[mat], rho0=params.rho0[mat], fluid=p.is_fluid.astype(v.dtype))

    def geometry(self, position, h, idx, start, stop) -> PairGeometry:
        return pair_geometry(self.kernel, self.box, position, h, idx, start=start, stop=stop,
                             h_average=self.h_average)

    # --- stage 3 ---------------------------------------------------------------------------
    def density_rate(self, view: ParticleView, geom: PairGeometry, params: Params):
        """d rho/dt for the fluid rows [n_fluid]."""
        nf = self.n_fluid
        pi = _rows(view, 0, nf)
        pj = gather(view.pad(), geom.j)
        drho = pair_sum(continuity, pi, pj, geom)
        if self.density_diffusion:
            gamma = params.gamma[0]

            def dd(a, b, g):
                return density_diffusion(a, b, g, params.delta, params.gravity, gamma)

            drho = drho + pair_sum(dd, pi, pj, geom)
        return drho

    # --- stage 5 ---------------------------------------------------------------------------
    def wall_update(self, view: ParticleView, geom_w: PairGeometry, params: Params, wall_velocity, p_background=0.0):
        """(p_w, v_ghost) for the wall rows from their fluid neighbours."""
        nf, nw = self.n_fluid, self.n_wall
        pi = _rows(view, nf, nf + nw)
        pj = gather(view.pad(), geom_w.j)
        sums = pair_sum(wall_sums, pi, pj, geom_w)
        zero_acc = jnp.zeros_like(wall_velocity)
        return wall_state(sums, params.gravity, zero_acc, wall_velocity, self.wall_bc == "no_slip", p_background)

    # --- stage 6 ---------------------------------------------------------------------------
    def acceleration(self, view: ParticleView, geom: PairGeometry, params: Params):
        """dv/dt for the fluid rows [n_fluid, d]."""
        nf = self.n_fluid
        pi = _rows(view, 0, nf)
        pj = gather(view.pad(), geom.j)
        alpha, beta = params.alpha, params.beta
        av, lv = self.artificial_viscosity, self.laminar_viscosity

        def momentum(a, b, g):
            acc = pressure_acceleration(a, b, g)
            if av:
                acc = acc + artificial_viscosity(a, b, g, alpha, beta)
            if lv:
                acc = acc + laminar_viscosity(a, b, g)
            return acc

        return pair_sum(momentum, pi, pj, geom) + params.gravity

    # --- after the step ---------------------------------------------------------------------
    def shift(self, view: ParticleView, geom: PairGeometry, h, spacing, params: Params):
        """Particle-shifting displacement [n_fluid, d] (physics/shifting.py)."""
        nf = self.n_fluid
        pi = _rows(view, 0, nf)
        pj = gather(view.pad(), geom.j)
        h_f = h[:nf]
        # normalise with the spacing implied by the particle's own h (= dx_i for h_mode 'fixed'; finite
        # for 'constant'/'adaptive' on graded models, where W(dx_i, h) can be 0)
        ratio = h_ratio_field(params.h_ratio, spacing, nf)
        ratio_f = ratio[:nf] if jnp.ndim(ratio) else ratio
        w_dx = self.kernel.w(h_f / ratio_f, h_f, self.dim)[:, None]
        g = eqx.tree_at(lambda q: q.w, geom, geom.w / w_dx)
        s = pair_sum(lambda a, b, q: shifting_sum(a, b, q, 1.0), pi, pj, g)
        return -params.shifting * (2.0 * h_f[:, None]) ** 2 * s

    # --- stage 7 ---------------------------------------------------------------------------
    def energy_rate(self, view: ParticleView, geom: PairGeometry, params: Params):
        nf = self.n_fluid
        pi = _rows(view, 0, nf)
        pj = gather(view.pad(), geom.j)
        return pair_sum(lambda a, b, g: energy_rate(a, b, g, params.alpha, params.beta), pi, pj, geom)


def _rows(view: ParticleView, start: int, stop: int) -> ParticleView:
    import jax

    return jax.tree_util.tree_map(lambda a: a[start:stop], view)
