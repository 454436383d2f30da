"""The multiphase stage order (two or more materials, density ratios up to 1000:1):

  1. density stage: continuity (volume form, Shi et al. 2017 = Colagrossi & Landrini 2003) and
     same-phase delta-SPH                                                        -> PairStage
  2. rho^{n+1} = rho^n + dt D; 3. p = EOS(rho) per material (own rho0, c0, gamma, background pressure)
  4. walls (Adami et al. 2012, per phase optionally; Hysing et al.'s free-slip sides) -> WallBoundary
  5. colour gradient n_i (Adami, Hu & Adams 2010)                               -> PairStage "colour"
  6. curvature sums of the unit normals (reproducing divergence)                -> PairStage "curvature"
  7. continuum surface force sigma kappa n / rho                                -> SurfaceForce
  8. forces: Hu & Adams (2006) pressure and viscosity, same-phase artificial viscosity -> PairStage
  9. + g                                                                         -> BodyForce

Stages 5-7 are present only when the scene has surface tension. Single-phase scenes keep
``wcsph_stages`` unchanged.
"""

from __future__ import annotations

import equinox as eqx

from ..physics.surface_tension import COLOUR_GRADIENT, CURVATURE_SUMS, ColourGradient, CurvatureSums, curvature
from .context import Context
from .stages import AbstractStage, BodyForce, DensityUpdate, EquationOfState, PairStage, WallBoundary


class SurfaceForce(AbstractStage):
    """dv_i/dt += sigma kappa_i n_i / rho_i on the fluid rows (CSF, Brackbill et al. 1992; n and kappa from
    the colour and curvature stages, ``physics/surface_tension.py``; sigma = ``params.surface_tension``)."""

    eps: float = eqx.field(static=True, default=0.01)

    def __call__(self, scheme, ctx: Context, params) -> Context:
        f = scheme.layout.fluid
        p = ctx.particles
        n = ctx.aux[COLOUR_GRADIENT][f]
        kappa = curvature(ctx.aux[CURVATURE_SUMS][f], n, p.h[f], scheme.dim, self.eps)
        acc = params.surface_tension * (kappa / p.density[f])[:, None] * n
        return ctx.replace(derivatives=ctx.derivatives.add("acceleration", acc))


def multiphase_stages(terms, *, walls: bool = True, surface_tension: bool = True, free_slip=(), inner=(),
                      eps: float = 0.01, per_phase_walls: bool = False) -> tuple:
    """The stages above for ``terms`` (density-rate terms first, the rest in the force stage); ``free_slip`` and
    ``inner`` (the tank's inner box: free-slip side walls push their uniform-pressure part along their normal
    only, ``physics.walls.push_axes``) for ``WallBoundary``;
    ``per_phase_walls``: the wall state per neighbouring phase (``physics/walls.py``: for interfaces that meet
    a wall; ~1.15x per step; False, the default: one state from all fluid neighbours, the same as per phase
    where only one phase meets a wall)."""
    terms = tuple(terms)
    for t in terms:
        if t.reads:
            raise ValueError(f"terms: {t.name} reads {', '.join(t.reads)}, which multiphase_stages does not make; "
                             "valid: terms without such fields (e.g. PressureGradient for CorrectedPressureGradient)")
    density = tuple(t for t in terms if t.produces == "density_rate")
    forces = tuple(t for t in terms if t.produces != "density_rate")
    stages = [PairStage("density", density), DensityUpdate(), EquationOfState()]
    if walls:
        stages.append(WallBoundary(free_slip=tuple(free_slip), inner=tuple(tuple(map(float, v)) for v in inner),
                                   per_phase=bool(per_phase_walls)))
    if surface_tension:
        stages += [PairStage("colour", (ColourGradient(),)), PairStage("curvature", (CurvatureSums(eps=eps),)),
                   SurfaceForce(eps=eps)]
    stages += [PairStage("forces", forces), BodyForce()]
    return tuple(stages)


def default_multiphase_terms(*, delta: bool = True, artificial: bool = False,
                             viscosity_mean: str = "harmonic", volumes: str = "product") -> tuple:
    """Continuity, same-phase delta-SPH (optional), Hu & Adams pressure and viscosity (``volumes``: their pair
    volume weights, ``physics.multiphase.pair_volumes``), same-phase artificial viscosity (optional)."""
    from ..physics import Continuity
    from ..physics.multiphase import (MultiphasePressure, MultiphaseViscosity, PhaseArtificialViscosity,
                                      PhaseDensityDiffusion)

    return (Continuity(), *([PhaseDensityDiffusion()] if delta else []), MultiphasePressure(volumes=volumes),
            MultiphaseViscosity(mean=viscosity_mean, volumes=volumes),
            *([PhaseArtificialViscosity()] if artificial else []))


__all__ = ["SurfaceForce", "default_multiphase_terms", "multiphase_stages"]
