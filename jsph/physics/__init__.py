"""Physics: pair terms (one per file, each an ``AbstractTerm``), pair geometry, EOS, smoothing length, modes."""

from .continuity import Continuity
from .density_diffusion import DensityDiffusion
from .energy import EnergyEquation
from .eos import Tait
from .modes import HAverage, HMode, WallBC
from .pressure import PressureGradient
from .shifting import ParticleShifting
from .term import AbstractTerm
from .viscosity import ArtificialViscosity, LaminarViscosity

__all__ = ["AbstractTerm", "ArtificialViscosity", "Continuity", "DensityDiffusion", "EnergyEquation", "HAverage",
           "HMode", "LaminarViscosity", "ParticleShifting", "PressureGradient", "Tait", "WallBC"]
