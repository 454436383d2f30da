"""Gradient-based calibration through whole rollouts: ``calibrate``, parameter ranges, targets, history."""

from ._body_target import BodySeriesTarget
from ._bubble_target import CentroidSeriesTarget
from ._bounds import DEFAULT_BOUNDS, Bounds, resolve_bounds
from ._history import plot_history, save_history
from ._targets import (
    AbstractTarget,
    AnalyticTarget,
    FieldTarget,
    SeriesTarget,
    field_target,
    fluid_kinetic_energy,
    target_from_spec,
)
from .calibrate import CalibrationResult, calibrate

__all__ = ["DEFAULT_BOUNDS", "AbstractTarget", "AnalyticTarget", "BodySeriesTarget", "Bounds", "CalibrationResult", "CentroidSeriesTarget", "FieldTarget",
           "SeriesTarget", "calibrate", "field_target", "fluid_kinetic_energy", "plot_history", "resolve_bounds",
           "save_history", "target_from_spec"]
