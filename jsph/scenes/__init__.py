"""Scene registry: ``make_scene(name, **options)``; each scene is a module with OPTIONS and build()."""

from __future__ import annotations

import importlib

from ._scene import COMMON_OPTIONS, Option, Scene

SCENES = ("dam_break", "dam_break_3d", "taylor_green", "poiseuille", "hydrostatic")


def scene_module(name: str):
    if name not in SCENES:
        raise ValueError(f"scene: unknown scene {name!r}; valid: {', '.join(SCENES)}")
    return importlib.import_module(f"jsph.scenes.{name}")


def make_scene(name: str, **options) -> Scene:
    """Build the scene ``name`` with the given options (see ``jsph scenes`` / ``scene_options``)."""
    scene = scene_module(name).build(**options)
    coarse = scene.options.get("h_ratio_coarse", 0.0)
    if coarse:
        if scene.options.get("graded", 1.0) <= 1.0:
            raise ValueError(f"h_ratio_coarse: needs a graded model (graded > 1), got graded = "
                             f"{scene.options.get('graded', 1.0)}")
        scene = scene.with_h_levels(float(scene.params.h_ratio), coarse)
    return scene


def scene_options(name: str) -> dict[str, Option]:
    return {**COMMON_OPTIONS, **scene_module(name).OPTIONS}


__all__ = ["SCENES", "Scene", "make_scene", "scene_options", "scene_module"]
