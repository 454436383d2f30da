"""The multiphase stage order (two or more materials, density ratios up to 1000:1):

  1. density stage: continuity (volume form, Shi et al. 2017 = Colagrossi & Landrini 2003) and
     same-phase delta-SPH                                                        -> PairStage
  2. rho^{n+1} = rho^n + dt D; 3. p = EOS(rho) per material (own rho0, c0, gamma, background pressure)
  4. walls (Adami et al. 2012, per phase optionally; Hysing et al.'s free-slip sides) -> WallBoundary
  5. colour gradient n_i (Adami, Hu & Adams 2010), and the velocity gradient where a force term reads it
     (the full viscous stress, ``physics/viscous_stress.py``)                   -> PairStage "colour"
  6. curvature sums of the unit normals (reproducing divergence)                -> PairStage "curvature"
  7. continuum surface force sigma kappa n / rho                                -> SurfaceForce
  8. forces: Hu & Adams (2006) pressure and viscosity (optionally with its transposed part, div(mu grad v^T)),
     same-phase artificial viscosity                                            -> PairStage
  9. + g                                                                         -> BodyForce

Stages 5-7 are present only when the scene has surface tension (without it the velocity gradient has a
stage of its own, "gradient"). Single-phase scenes keep
``wcsph_stages`` unchanged.
"""

from __future__ import annotations

import equinox as eqx

from ..physics.surface_tension import (
    COLOUR_GRADIENT,
    CURVATURE_SUMS,
    ColourGradient,
    CurvatureSums,
    curvature,
)
from ..physics.viscous_stress import (
    PHASE_MOMENT,
    VELOCITY_GRADIENT,
    VELOCITY_GRADIENT_SUMS,
    PhaseMoment,
    PhaseVelocityGradientSums,
    corrected_gradient,
)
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


class VelocityGradientCorrection(AbstractStage):
    """aux ``velocity_gradient`` [N, d, d] = M_i^-1 S_i from the phase sums of the colour (or gradient) stage
    (``physics.viscous_stress.corrected_gradient``; zero on wall rows, which have no sums)."""

    def __call__(self, scheme, ctx: Context, params) -> Context:
        g = corrected_gradient(ctx.aux[VELOCITY_GRADIENT_SUMS], ctx.aux[PHASE_MOMENT])
        return ctx.replace(aux={**ctx.aux, VELOCITY_GRADIENT: g})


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
        other = [r for r in t.reads if r != VELOCITY_GRADIENT]
        if other:
            raise ValueError(f"terms: {t.name} reads {', '.join(other)}, which multiphase_stages does not make; "
                             "valid: terms without such fields (e.g. PressureGradient for CorrectedPressureGradient)"
                             f" or reading {VELOCITY_GRADIENT} only")
    gradient = ((PhaseVelocityGradientSums(), PhaseMoment()) if any(VELOCITY_GRADIENT in t.reads for t in terms)
                else ())
    density = tuple(t for t in terms if t.produces == "density_rate")
    forces = tuple(t for t in terms if t.produces != "density_rate")
    stages = [PairStage("density", density), DensityUpdate(), EquationOfState()]
    if walls:
        stages.append(WallBoundary(free_slip=tuple(free_slip), inner=tuple(tuple(map(float, v)) for v in inner),
                                   per_phase=bool(per_phase_walls)))
    correction = [VelocityGradientCorrection()] if gradient else []
    if surface_tension:  # the velocity gradient's sums share the colour stage's gather
        stages += [PairStage("colour", (ColourGradient(), *gradient)), *correction,
                   PairStage("curvature", (CurvatureSums(eps=eps),)), SurfaceForce(eps=eps)]
    elif gradient:
        stages += [PairStage("gradient", gradient), *correction]
    stages += [PairStage("forces", forces), BodyForce()]
    return tuple(stages)


#: the viscous stress of the multiphase terms: "laplacian" div(mu grad v) (Hu & Adams 2006) | "full"
#: div(mu (grad v + grad v^T)), the Laplacian form plus ``physics.viscous_stress.TransposedViscousStress`` |
#: "rotation_free" the same stress in one pass, ``physics.viscous_stress.RotationFreeViscosity``
VISCOUS_STRESS = ("laplacian", "full", "rotation_free")


def default_multiphase_terms(*, delta: bool = True, artificial: bool = False,
                             viscosity_mean: str = "harmonic", volumes: str = "product",
                             viscous_stress: str = "laplacian") -> tuple:
    """Continuity, same-phase delta-SPH (optional), Hu & Adams pressure and viscosity (``volumes``: their pair
    volume weights, ``physics.multiphase.pair_volumes``; ``viscous_stress``: ``VISCOUS_STRESS``), same-phase
    artificial viscosity (optional)."""
    from ..physics import Continuity
    from ..physics.multiphase import (
        MultiphasePressure,
        MultiphaseViscosity,
        PhaseArtificialViscosity,
        PhaseDensityDiffusion,
    )
    from ..physics.viscous_stress import RotationFreeViscosity, TransposedViscousStress

    if viscous_stress not in VISCOUS_STRESS:
        raise ValueError(f"viscous_stress: must be one of {', '.join(VISCOUS_STRESS)}, got {viscous_stress!r}")
    if viscous_stress == "rotation_free":
        viscous = [RotationFreeViscosity(mean=viscosity_mean, volumes=volumes)]
    else:
        viscous = [MultiphaseViscosity(mean=viscosity_mean, volumes=volumes),
                   *([TransposedViscousStress(volumes=volumes)] if viscous_stress == "full" else [])]
    return (Continuity(), *([PhaseDensityDiffusion()] if delta else []), MultiphasePressure(volumes=volumes),
            *viscous, *([PhaseArtificialViscosity()] if artificial else []))


__all__ = ["SurfaceForce", "VelocityGradientCorrection", "default_multiphase_terms", "multiphase_stages"]
