"""Physics: pair terms (one per file, each an ``AbstractTerm``), pair geometry, EOS, smoothing length, modes."""

from .ale import ALEDensity, ALEVelocity, ShiftingVelocity
from .continuity import Continuity
from .density_diffusion import DensityDiffusion
from .energy import EnergyEquation
from .eos import Tait
from .free_surface import KernelGradient, PositionMoment
from .modes import HAverage, HMode, WallBC
from .multiphase import MultiphasePressure, MultiphaseViscosity, PhaseArtificialViscosity, PhaseDensityDiffusion
from .pressure import CorrectedPressureGradient, DifferencePressureGradient, PressureGradient
from .riemann import RiemannContinuity, RiemannPressureGradient
from .shifting import ParticleShifting
from .surface_tension import ColourGradient, CurvatureSums
from .term import AbstractTerm
from .viscosity import ArtificialViscosity, LaminarViscosity
from .viscous_correction import CorrectedLaminarViscosity, LaplacianMoment
from .viscous_stress import (PhaseMoment, PhaseVelocityGradientSums, RotationFreeViscosity,
                             TransposedViscousStress)

__all__ = ["ALEDensity", "ALEVelocity", "AbstractTerm", "ArtificialViscosity", "ColourGradient", "Continuity",
           "CorrectedLaminarViscosity", "CorrectedPressureGradient", "DifferencePressureGradient",
           "CurvatureSums", "DensityDiffusion", "EnergyEquation", "HAverage", "HMode", "KernelGradient", "LaminarViscosity",
           "LaplacianMoment",
           "MultiphasePressure", "MultiphaseViscosity", "ParticleShifting", "PhaseArtificialViscosity",
           "PhaseDensityDiffusion", "PhaseMoment", "PhaseVelocityGradientSums", "PositionMoment",
           "PressureGradient", "RiemannContinuity",
           "RiemannPressureGradient", "RotationFreeViscosity", "ShiftingVelocity", "Tait",
           "TransposedViscousStress", "WallBC"]
