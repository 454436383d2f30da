"""The standard weakly-compressible stage order (Shi et al. 2017 equations with variable h):

  -. moment stage (all rows for L, fluid rows for s alone): M_i for the kernel-gradient correction L_i
     (``physics.pressure.CorrectedPressureGradient``) and tr B_i for the Laplacian
     correction s_i (``physics.viscous_correction``)         -> PairStage, GradientCorrection, ViscousCorrection
  0. transport stage: the shifting velocity du (consistent shifting only,
     ``physics/ale.py``; an auxiliary field the later terms read)             -> PairStage
     [free surface: du's free-surface rule (``physics/free_surface.py``)]      -> FreeSurfaceShift
  1. density stage: the pair terms producing d rho/dt (continuity, delta-SPH)   -> PairStage
  2. rho^{n+1} = rho^n + dt D (fluid)                                            -> DensityUpdate
  3. p = EOS(rho) per material (fluid)                                           -> EquationOfState
  4. wall/body pressure, density, ghost velocity (Adami et al. 2012)            -> WallBoundary
  5. force stage: every other pair term (pressure, viscosities, energy, shift)  -> PairStage
  6. force of the fluid on the rigid bodies (scenes with bodies)                 -> BodyLoads
  7. + g                                                                         -> BodyForce
  8. shift = dt du (consistent shifting only)                                   -> ShiftDisplacement

Forces see the density and pressure of step 2-3 (the semi-implicit KDK order of the seed's
scheme): the density update lives in the stage list, not in the integrator, so this is the one
place where the order is written.
"""

from __future__ import annotations

from ..physics.continuity import Continuity
from ..physics.pressure import PressureGradient
from ..physics.viscosity import ArtificialViscosity
from ..physics.ale import SHIFT_VELOCITY
from ..physics.free_surface import GRADIENT_CORRECTION, KERNEL_GRADIENT, SURFACE_MOMENT, PositionMoment
from ..physics.viscous_correction import VISCOUS_CORRECTION, LaplacianMoment
from .stages import (BodyForce, BodyLoads, DensityUpdate, EquationOfState, FreeSurfaceShift, GradientCorrection,
                     PairStage, ShiftDisplacement, ViscousCorrection, WallBoundary)

#: the terms of a scene that lists none: continuity, pressure gradient, Monaghan viscosity
DEFAULT_TERMS = (Continuity(), PressureGradient(), ArtificialViscosity())


def wcsph_stages(terms=DEFAULT_TERMS, *, walls: bool = True, bodies: bool = False) -> tuple:
    """The standard stages for ``terms`` (density-rate terms first, everything else in the force stage;
    ``bodies``: the loads on rigid bodies from the momentum terms)."""
    terms = tuple(terms)
    transport_fields = (SHIFT_VELOCITY, SURFACE_MOMENT, KERNEL_GRADIENT)
    corrected = any(GRADIENT_CORRECTION in t.reads for t in terms)
    viscous = any(VISCOUS_CORRECTION in t.reads for t in terms)
    moments = corrected or viscous
    # physics.free_surface's shift rule needs both of its sums (the moment may come from the correction's stage)
    free_surface_rule = (any(t.produces == KERNEL_GRADIENT for t in terms)
                         and (moments or any(t.produces == SURFACE_MOMENT for t in terms)))
    # with a correction, M comes from its own stage over all rows (walls get their own L), computed once
    transport = tuple(t for t in terms if t.produces in transport_fields
                      and not (moments and t.produces == SURFACE_MOMENT))
    density = tuple(t for t in terms if t.produces == "density_rate")
    forces = tuple(t for t in terms if t.produces not in ("density_rate", *transport_fields))
    stages = []
    if moments:  # walls need their own L (the pressure correction), not their own s: fluid rows do for s alone
        sums = (PositionMoment(),) + ((LaplacianMoment(),) if viscous else ())
        stages.append(PairStage("moment", sums, rows="all" if corrected else "fluid"))
        stages += [GradientCorrection()] if corrected else []
        stages += [ViscousCorrection()] if viscous else []
    stages += [PairStage("transport", transport)] if transport else []
    if free_surface_rule and any(t.produces == SHIFT_VELOCITY for t in transport):
        stages.append(FreeSurfaceShift())
    stages += [PairStage("density", density), DensityUpdate(), EquationOfState()]
    if walls:
        stages.append(WallBoundary())
    stages.append(PairStage("forces", forces))
    if bodies:
        stages.append(BodyLoads(tuple(t for t in forces if t.produces == "acceleration" and t.neighbours == "all"
                                      and t.is_force)))
    stages.append(BodyForce())
    if any(t.produces == SHIFT_VELOCITY for t in transport):
        stages.append(ShiftDisplacement())
    return tuple(stages)
