"""2D asymmetric (heeled) wedge entering calm water with free 3-DOF motion: it falls, drifts and rolls.

The seed's asymmetric wedge case. No tabulated experiment exists for it (``04_wedge_entry/README.md``),
so the parameters are those of the free-fall wedge of Yettou et al. (2006) (breadth 1.2 m, deadrise
25 deg, 94 kg per unit width, 5.05 m/s downwards at first contact, water 1.1 m deep, tank 2.5 m) with a
heel of 10 deg about the apex and every degree of freedom free (x, y, rotation): the inertia is that of a
uniform triangular plate of the wedge's mass about its centroid, unless ``inertia`` is given. The
unequal wetted faces give a horizontal force and a roll moment; the histories (force, moment, drift,
roll angle) are the scene's output (``/diagnostics/body_*``), compared across uniform and graded models
in docs/water_entry.md. Default dx = 0.01 m, t_end = 0.04 s.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from ._options import Option, positive
from ._wedge import COMMON, build_wedge, penetration_figure, wedge_series

if TYPE_CHECKING:
    from ._scene import Scene

DESCRIPTION = "2D heeled wedge entering water, free 3-DOF (falls, drifts, rolls)"

OPTIONS = {
    **COMMON,
    "beta": Option(25.0, float, "deadrise angle [deg]", lambda v: 5 <= v <= 60, "5..60"),
    "heel": Option(10.0, float, "heel angle [deg] (about the apex)", lambda v: abs(v) <= 30, "-30..30"),
    "mass": Option(94.0, float, "wedge mass per unit width [kg/m]", positive, "> 0"),
    "inertia": Option(0.0, float, "moment of inertia about the centre of mass [kg m^2 / m] (0: uniform plate)",
                      lambda v: v >= 0, ">= 0"),
    "speed": Option(5.05, float, "entry speed [m/s] (downwards)", positive, "> 0"),
    "vx": Option(0.0, float, "horizontal entry velocity [m/s]", lambda v: abs(v) <= 50, "-50..50"),
}


def build(**given) -> Scene:
    from ._options import resolve_options

    opts = resolve_options("wedge_asymmetric", OPTIONS, given)

    def validate(path):
        """No reference exists: the run's key figures (peak loads, drift and roll at the end, penetrations)."""
        s = wedge_series(path)
        out = {"force_x_peak": float(np.max(np.abs(s["force"][:, 0]))), "force_y_peak": float(np.max(s["force"][:, 1])),
               "moment_peak": float(np.max(np.abs(s["torque"]))), "drift_end": float(s["position"][-1, 0] -
                                                                                     s["position"][0, 0]),
               "roll_end_deg": float(np.degrees(s["angle"][-1] - s["angle"][0])),
               "speed_end": float(-s["velocity"][-1, 1])}
        return {**out, **penetration_figure(s)}

    return build_wedge("wedge_asymmetric", OPTIONS, given, description=DESCRIPTION, speed=opts["speed"],
                       vx=opts["vx"], mass=opts["mass"], inertia=opts["inertia"] or None, free=(1, 1, 1),
                       heel=opts["heel"], t_end=0.04, validate=validate)
