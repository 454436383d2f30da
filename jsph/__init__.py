"""jsph: differentiable, vectorised weakly-compressible SPH in pure JAX with space-variable h.

Layers (dependencies point one way; ``tests/test_layers.py`` checks it):
kernels, space, state, params, layout, bodies -> neighbors -> physics (pair terms) -> scheme (stages)
-> integrator -> run (core scan, rollout, batch) -> io -> driver / scenes / calibration -> cli.

Public names are loaded on first use (``import jsph`` does not import JAX).
"""

from __future__ import annotations

import importlib

from ._version import __version__

_EXPORTS = {
    "Box": "space", "Params": "params", "Particles": "state", "FLUID": "state", "WALL": "state", "BODY": "state",
    "Layout": "layout", "Block": "layout", "Bodies": "bodies",
    "CubicSpline": "kernels", "QuinticSpline": "kernels", "WendlandC2": "kernels",
    "Scheme": "scheme", "PairStage": "scheme", "Derivatives": "scheme", "wcsph_stages": "scheme",
    "AbstractTerm": "physics", "Continuity": "physics", "DensityDiffusion": "physics",
    "PressureGradient": "physics", "ArtificialViscosity": "physics", "LaminarViscosity": "physics",
    "CorrectedLaminarViscosity": "physics",
    "EnergyEquation": "physics", "ParticleShifting": "physics", "ShiftingVelocity": "physics",
    "ALEDensity": "physics", "ALEVelocity": "physics",
    "SimState": "integrator", "StepInfo": "integrator", "kick_drift_kick": "integrator",
    "AdaptiveStep": "integrator", "FixedStep": "integrator", "PrescribedMotion": "integrator",
    "SlidingWall": "integrator",
    "Frame": "run.rollout", "Rollout": "run.rollout", "make_rollout": "run.rollout", "rollout": "run.rollout",
    "RolloutError": "run.flags", "SimulationError": "run.flags",
    "run_batch": "run.batch", "sweep": "run.batch", "grid": "run.batch", "settle": "run.settle",
    "simulate": "driver", "RunSummary": "driver",
    "make_scene": "scenes", "SCENES": "scenes", "register_scene": "scenes", "scene_options": "scenes",
    "scene_names": "scenes", "SceneBuilder": "scenes", "Material": "scenes", "GradedReachWarning": "scenes",
    "calibrate": "calibration", "CalibrationResult": "calibration",
}

__all__ = sorted(_EXPORTS) + ["__version__"]


def __getattr__(name: str):
    if name in _EXPORTS:
        value = getattr(importlib.import_module(f".{_EXPORTS[name]}", __name__), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'jsph' has no attribute {name!r}")


def __dir__():
    return __all__
