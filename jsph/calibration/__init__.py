"""Helpers of ``jsph.calibrate``: parameter ranges, targets, history (see ``jsph/calibrate.py``)."""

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

__all__ = ["DEFAULT_BOUNDS", "AbstractTarget", "AnalyticTarget", "Bounds", "FieldTarget", "SeriesTarget",
           "field_target", "fluid_kinetic_energy", "plot_history", "resolve_bounds", "save_history",
           "target_from_spec"]
