"""jsph: differentiable, vectorised weakly-compressible SPH in pure JAX with space-variable h.

Layers (dependencies point one way): kernels, space, state -> neighbors -> physics (pair terms)
-> scheme -> integrator -> run (chunks, driver) -> scenes / io / cli.
"""

__version__ = "0.1.0"

from .integrator import SimState, StepInfo, kick_drift_kick  # noqa: E402
from .kernels import CubicSpline, QuinticSpline, WendlandC2  # noqa: E402
from .params import Params  # noqa: E402
from .run.driver import simulate  # noqa: E402
from .scenes import SCENES, make_scene  # noqa: E402
from .scheme import WCSPH  # noqa: E402
from .space import Box  # noqa: E402
from .state import BODY, FLUID, WALL, Particles  # noqa: E402

__all__ = ["Box", "CubicSpline", "FLUID", "WALL", "BODY", "Params", "Particles", "QuinticSpline", "SCENES",
           "SimState", "StepInfo", "WCSPH", "WendlandC2", "kick_drift_kick", "make_scene", "simulate"]
from .batch import grid, run_batch, sweep
from .calibrate import CalibrationResult, calibrate
from .rollout import Frame, Rollout, RolloutError, make_rollout, rollout

__all__ += ["CalibrationResult", "Frame", "Rollout", "RolloutError", "calibrate", "grid", "make_rollout", "rollout",
            "run_batch", "sweep"]
