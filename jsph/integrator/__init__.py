"""Time integration: the KDK integrator, time-step control, wall motions, state and per-step info."""

from .flags import BAD_DENSITY, BAD_NAMES, BAD_NONFINITE, BAD_OUTSIDE, blowup_bits
from .kdk import kick_drift_kick, step_info
from .motion import (AbstractMotion, ConstantVelocity, Oscillation, PrescribedMotion, SlidingWall,
                     constant_velocity, oscillation)
from .rigid import RigidBodies
from .simstate import SimState, StepInfo
from .timestep import AbstractTimeStep, AdaptiveStep, FixedStep

__all__ = ["AbstractMotion", "ConstantVelocity", "Oscillation", "AbstractTimeStep", "AdaptiveStep", "BAD_DENSITY", "BAD_NAMES", "BAD_NONFINITE",
           "BAD_OUTSIDE", "FixedStep", "PrescribedMotion", "RigidBodies", "SimState", "SlidingWall", "StepInfo", "blowup_bits",
           "constant_velocity", "kick_drift_kick", "oscillation", "step_info"]
