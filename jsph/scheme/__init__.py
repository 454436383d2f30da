"""Schemes: ordered stages of pair terms (``Scheme``), the standard WCSPH order, and their results."""

from .context import Context, Derivatives
from .scheme import Scheme
from .stages import (AbstractStage, BodyForce, BodyLoads, DensityUpdate, EquationOfState, FreeSurfaceShift,
                     GradientCorrection, PairStage, VelocityDamping, ViscousCorrection, WallBoundary)
from .multiphase import SurfaceForce, default_multiphase_terms, multiphase_stages
from .wcsph import DEFAULT_TERMS, wcsph_stages

__all__ = ["AbstractStage", "BodyForce", "BodyLoads", "Context", "DEFAULT_TERMS", "DensityUpdate", "Derivatives",
           "EquationOfState", "PairStage", "Scheme", "SurfaceForce", "WallBoundary", "default_multiphase_terms",
           "multiphase_stages", "FreeSurfaceShift", "GradientCorrection", "VelocityDamping", "ViscousCorrection",
           "wcsph_stages"]
