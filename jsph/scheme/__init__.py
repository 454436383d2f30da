"""Schemes: ordered stages of pair terms (``Scheme``), the standard WCSPH order, and their results."""

from .context import Context, Derivatives
from .scheme import Scheme
from .stages import AbstractStage, BodyForce, BodyLoads, DensityUpdate, EquationOfState, PairStage, WallBoundary
from .wcsph import DEFAULT_TERMS, wcsph_stages

__all__ = ["AbstractStage", "BodyForce", "BodyLoads", "Context", "DEFAULT_TERMS", "DensityUpdate", "Derivatives",
           "EquationOfState", "PairStage", "Scheme", "WallBoundary", "wcsph_stages"]
