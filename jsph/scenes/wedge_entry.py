"""2D wedge entering calm water at constant velocity (prescribed motion): force against von Karman and Wagner.

A wedge of breadth B (default 1.2 m) and deadrise ``beta`` (default 30 deg) touches the free surface at
t = 0 and moves with the constant velocity (vx, -V) (default V = 5 m/s; ``heel`` rotates it about the
apex: asymmetric entry; ``vx``: oblique entry). Water depth 1.1 m, tank 2.5 m (``_wedge.py``). The
force on the wedge is summed from the same pair terms that act on the fluid (``BodyLoads``).
Classical bounds for a symmetric wedge (per unit width, t from first contact; derived in
docs/water_entry.md): von Karman (1929) F = rho pi V^3 t / tan^2 beta (no pile-up), Wagner (1932)
F = rho pi^3 V^3 t / (4 tan^2 beta) (wetted half-width pi/2 V t / tan beta); the exact similarity
solution lies between them. Validation: the force coefficient C = F tan^2 beta / (rho V^3 t), averaged
while the wetted half-width (Wagner) is between 20 % and 90 % of the half-breadth, against the two
bounds (pi and pi^3/4), and its spread (self-similarity: C constant in t). Default dx = 0.01 m,
t_end = the time the Wagner wetted width reaches the chines (at most 0.04 s).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from ._options import Option, positive
from ._wedge import COMMON, RHO0, build_wedge, penetration_figure, wedge_series

if TYPE_CHECKING:
    from ._scene import Scene

DESCRIPTION = "2D wedge entering water at constant speed; force vs von Karman / Wagner"

OPTIONS = {
    **COMMON,
    "speed": Option(5.0, float, "entry speed V [m/s] (downwards)", positive, "> 0"),
    "vx": Option(0.0, float, "horizontal velocity [m/s] (oblique entry)", lambda v: abs(v) <= 50, "-50..50"),
    "heel": Option(0.0, float, "heel angle [deg] (asymmetric entry; about the apex)", lambda v: abs(v) <= 30,
                   "-30..30"),
}


def chine_time(breadth: float, beta: float, speed: float) -> float:
    """Time at which Wagner's wetted half-width (pi/2) V t / tan beta reaches the half-breadth."""
    return 0.5 * breadth * math.tan(math.radians(beta)) / (0.5 * math.pi * speed)


def force_coefficient(t, force_y, beta: float, speed: float, rho: float = RHO0):
    """C(t) = F tan^2 beta / (rho V^3 t) (nan at t = 0)."""
    t = np.asarray(t, float)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(t > 0, force_y * math.tan(math.radians(beta)) ** 2 / (rho * speed**3 * t), np.nan)


def build(**given) -> Scene:
    from ._options import resolve_options

    opts = resolve_options("wedge_entry", OPTIONS, given)
    B, beta, V = opts["breadth"], opts["beta"], opts["speed"]
    t_chine = chine_time(B, beta, V)

    def validate(path):
        s = wedge_series(path)
        t = s["time"]
        sel = (t >= 0.2 * t_chine) & (t <= 0.9 * t_chine)
        c = force_coefficient(t, s["force"][:, 1], beta, V)[sel]
        out = {"force_coefficient_mean": float(np.mean(c)) if c.size else float("nan"),
               "force_coefficient_spread": float(np.std(c) / np.mean(c)) if c.size else float("nan"),
               "von_karman": math.pi, "wagner": math.pi**3 / 4, "n_points": int(c.size)}
        return {**out, **penetration_figure(s)}

    return build_wedge("wedge_entry", OPTIONS, given, description=DESCRIPTION, speed=V, vx=opts["vx"], mass=100.0,
                       free=(0, 0, 0), heel=opts["heel"], t_end=min(0.04, t_chine), validate=validate)
