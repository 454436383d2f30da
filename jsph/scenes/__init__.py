"""Scenes: ``make_scene(name_or_path, **options)``, the registry, and the public API to write scenes.

Built-in scenes are modules ``jsph.scenes.<name>`` (OPTIONS, DESCRIPTION, ``build(**options)``), each
written on :class:`SceneBuilder`, the same public API a user's scene file uses (see
docs/custom_scene.md and docs/examples/custom_scene.py). ``make_scene`` also takes a registered name
(:func:`register_scene`), a name another package declares in the entry-point group ``jsph.scenes``,
or a path ``file.py`` whose ``scene(**options)`` builds the scene. ``SCENES`` lists the names
(built-ins first; evaluated on access, so registrations and installed plug-ins show up).
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING

from ..geometry import AbstractROI, BoxSurface, GradedReachWarning, Plane, Point, Sphere
from ._options import COMMON_OPTIONS, Option, check_resolution, positive
from ._parts import Material
from ._registry import (BUILTIN_SCENES, ENTRY_POINT_GROUP, SceneEntry, register_scene, scene_entry, scene_names,
                        unregister_scene)

if TYPE_CHECKING:  # static view of the lazy names (type checkers, the API docs)
    from ._analytic import AbstractAnalyticLoss, HydrostaticPressure, KineticEnergyDecay, PoiseuilleProfile
    from ._builder import SceneBuilder
    from ._scene import Scene, stable_dt

#: names that load the solver (JAX) when first used: ``import jsph.scenes`` itself stays light, so
#: ``jsph scenes``/``jsph options`` and a built-in scene's size check answer before JAX is imported
_LAZY = {"AbstractAnalyticLoss": "_analytic", "HydrostaticPressure": "_analytic", "KineticEnergyDecay": "_analytic",
         "PoiseuilleProfile": "_analytic", "SceneBuilder": "_builder", "Scene": "_scene", "stable_dt": "_scene"}


def scene_module(name: str) -> SceneEntry:
    """The scene ``name`` (built-in, registered, entry point, or a ``.py`` path) as a module-like
    :class:`SceneEntry` (``build``, ``OPTIONS``, ``DESCRIPTION``, ``__doc__``); unknown -> ValueError."""
    return scene_entry(name)


def make_scene(name: str, **options) -> Scene:
    """Build the scene ``name`` (or the file ``name``.py) with the given options (see ``jsph scenes`` /
    ``scene_options``)."""
    entry = scene_entry(name)
    scene = entry.build(**options)
    from ._scene import Scene  # after build: a built-in refuses a hopeless size before the solver loads

    if not isinstance(scene, Scene):
        raise ValueError(f"scene {name!r}: {entry.source} returned {type(scene).__name__}, expected a "
                         f"jsph.scenes.Scene (build it with jsph.scenes.SceneBuilder)")
    coarse = scene.options.get("h_ratio_coarse", 0.0)
    if coarse:
        if scene.options.get("graded", 1.0) <= 1.0:
            raise ValueError(f"h_ratio_coarse: needs a graded model (graded > 1), got graded = "
                             f"{scene.options.get('graded', 1.0)}")
        scene = scene.with_h_levels(float(scene.params.h_ratio), coarse)
    return scene


def scene_options(name: str) -> dict[str, Option]:
    """Documented options of the scene ``name`` (or file): COMMON_OPTIONS plus its own."""
    return scene_entry(name).options()


def __getattr__(attr):
    if attr == "SCENES":
        return scene_names()
    if attr in _LAZY:
        return getattr(importlib.import_module(f"{__name__}.{_LAZY[attr]}"), attr)
    raise AttributeError(f"module {__name__!r} has no attribute {attr!r}")


__all__ = ["AbstractAnalyticLoss", "AbstractROI", "BUILTIN_SCENES", "BoxSurface", "COMMON_OPTIONS",
           "ENTRY_POINT_GROUP", "GradedReachWarning", "HydrostaticPressure", "KineticEnergyDecay", "Material",
           "Option", "Plane", "Point", "PoiseuilleProfile", "SCENES", "Scene", "SceneBuilder", "SceneEntry",
           "Sphere", "check_resolution", "make_scene", "positive", "register_scene", "scene_module",
           "scene_names", "scene_options", "stable_dt", "unregister_scene"]
