"""2D free-falling wedge entering calm water (Yettou, Desrochers & Champoux 2006), vertical motion only.

Wedge: breadth 1.2 m, deadrise 25 deg, mass 94 kg per unit width (the set-up of Yettou et al. 2006 as
used in SPH studies, e.g. Sun et al. 2015, Ocean Eng.), apex touching the free surface at t = 0 with
5.05 m/s downwards; it may only move vertically (free = (0, 1, 0)) under gravity and the fluid's
force, summed from the same pair terms that act on the fluid (``scheme.stages.BodyLoads``). Water
depth 1.1 m, tank 2.5 m wide (open top), dummy-particle walls and wedge (Adami et al. 2012).
Validation: the wedge's vertical speed against the experiment's
(``../shared/reference/04_wedge_entry/yettou2006_freefall_wedge_velocity_digitised_sun2015.csv``, digitised
from Sun et al. 2015) over 0..40 ms: mean and max relative error. Default dx = 0.01 m, t_end = 0.04 s.
Graded model (``graded`` = R > 1): dx in the impact zone (0.9 m either side of the entry point, 0.6 m
deep), R dx far from it (``_wedge.py``).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from ._options import Option, positive
from ._wedge import COMMON, build_wedge, penetration_figure, wedge_series

if TYPE_CHECKING:
    from ._scene import Scene

DESCRIPTION = "2D free-falling wedge (Yettou et al. 2006), 94 kg at 5.05 m/s; speed vs experiment"

OPTIONS = {
    **COMMON,
    "beta": Option(25.0, float, "deadrise angle [deg]", lambda v: 5 <= v <= 60, "5..60"),
    "mass": Option(94.0, float, "wedge mass per unit width [kg/m]", positive, "> 0"),
    "speed": Option(5.05, float, "entry speed [m/s] (downwards)", positive, "> 0"),
}

REFERENCE = "04_wedge_entry/yettou2006_freefall_wedge_velocity_digitised_sun2015.csv"


def reference_velocity():
    """(t [s], downward speed [m/s]) of the Yettou et al. (2006) experiment (digitised)."""
    import os

    from ..reference import reference_dir

    data = np.loadtxt(os.path.join(reference_dir(), REFERENCE), delimiter=",", comments="#")  # no header row
    return data[:, 0] * 1e-3, data[:, 1]


def velocity_error(t, speed, t_max: float = 0.04) -> dict:
    """Relative error of the simulated downward speed against the experiment at its times <= t_max."""
    t_ref, v_ref = reference_velocity()
    sel = t_ref <= min(t_max, float(np.max(t)))
    if not sel.any():
        return {"velocity_mean_rel_error": float("nan"), "velocity_max_rel_error": float("nan"), "n_points": 0}
    rel = (np.interp(t_ref[sel], t, speed) - v_ref[sel]) / v_ref[sel]
    return {"velocity_mean_rel_error": float(np.abs(rel).mean()), "velocity_max_rel_error": float(np.abs(rel).max()),
            "velocity_mean_signed_rel_error": float(rel.mean()), "n_points": int(sel.sum())}


def build(**given) -> Scene:
    from ._options import resolve_options

    opts = resolve_options("wedge_drop", OPTIONS, given)

    def validate(path):
        s = wedge_series(path)
        out = velocity_error(s["time"], -s["velocity"][:, 1])
        return {**out, **penetration_figure(s)}

    return build_wedge("wedge_drop", OPTIONS, given, description=DESCRIPTION, speed=opts["speed"], vx=0.0,
                       mass=opts["mass"], free=(0, 1, 0), t_end=0.04, validate=validate)
