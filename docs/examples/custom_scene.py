"""Water column hitting a rectangular obstacle in a closed tank (2D), graded around the obstacle.

A column ``column_width`` x ``column_height`` at the left wall of a closed tank (lid included)
collapses under gravity; the surge runs along the floor and hits a rectangular obstacle standing on
the floor at ``obstacle_x``. Walls and obstacle are dummy particles (Adami et al. 2012), Tait EOS,
c0 = c0_factor * sqrt(2 g column_height), artificial viscosity and delta-SPH.

Graded by default (``graded`` = 2, the particle diffusion model of Shi et al. 2017; ``--graded 1``
gives the uniform model): the column is fine (dx) at its front, bottom and top faces (the surge front,
the floor and the free surface) and coarse inside; the tank walls are fine around the obstacle and
along the floor the surge runs on, and coarsen away from them (the lid, the upper side walls, the
floor behind the obstacle); the obstacle is fine at its faces and coarse inside. ``bed_depth`` > 0
adds a water layer on the floor from the column to the far wall, graded around the obstacle: the
fluid is removed where the obstacle stands.

Run it (options as for built-in scenes):

    jsph run docs/examples/custom_scene.py --t-end 0.05
    jsph options docs/examples/custom_scene.py
    python -c "import jsph; s = jsph.make_scene('docs/examples/custom_scene.py', dx=0.01); print(s.n_particles)"

Only public names are used: ``jsph.scenes`` (SceneBuilder, Option, BoxSurface, positive).
"""

from __future__ import annotations

import math

import numpy as np

from jsph.physics import ArtificialViscosity, Continuity, DensityDiffusion, PressureGradient
from jsph.scenes import BoxSurface, Option, SceneBuilder, positive

DESCRIPTION = "2D water column hitting a rectangular obstacle in a closed tank, graded around the obstacle"

OPTIONS = {
    "column_width": Option(0.3, float, "water column width [m]", positive, "> 0"),
    "column_height": Option(0.6, float, "water column height [m]", positive, "> 0"),
    "tank_length": Option(1.6, float, "tank length [m]", positive, "> 0"),
    "tank_height": Option(0.8, float, "tank height [m] (closed by a lid)", positive, "> 0"),
    "obstacle_x": Option(1.0, float, "left face of the obstacle [m]", positive, "> 0"),
    "obstacle_width": Option(0.12, float, "obstacle width [m]", positive, "> 0"),
    "obstacle_height": Option(0.16, float, "obstacle height [m]", positive, "> 0"),
    "bed_depth": Option(0.0, float, "depth of a water layer on the floor right of the column [m] (0 = dry bed)",
                        lambda v: v >= 0, ">= 0"),
    "c0_factor": Option(10.0, float, "c0 = factor * sqrt(2 g column_height)", lambda v: v >= 2, ">= 2"),
    "alpha": Option(0.02, float, "artificial viscosity alpha", lambda v: 0 <= v <= 2, "0..2"),
    "delta": Option(0.1, float, "delta-SPH coefficient (0 = off)", lambda v: 0 <= v <= 1, "0..1"),
    # a scene may change the default of a common option: this one is graded unless told otherwise
    "graded": Option(2.0, float, "stretching ratio dx_max/dx_min of the particle diffusion model (1 = uniform)",
                     lambda v: 1.0 <= v <= 100.0, "1 <= graded <= 100"),
}

G = 9.81
RHO0 = 1000.0


def scene(**options):
    """The scene for these options (``jsph run FILE --set KEY=VALUE`` passes them here)."""
    b = SceneBuilder("custom_scene", OPTIONS, options, dim=2, gravity=(0.0, -G), description=DESCRIPTION)
    o = b.options
    a, h = o["column_width"], o["column_height"]
    L, H = o["tank_length"], o["tank_height"]
    x0, w, ho = o["obstacle_x"], o["obstacle_width"], o["obstacle_height"]
    if not (a < x0 and x0 + w < L and h < H and ho < H and o["bed_depth"] < ho):
        raise ValueError("custom_scene: need column_width < obstacle_x < obstacle_x + obstacle_width < tank_length, "
                         "column_height and obstacle_height < tank_height, bed_depth < obstacle_height")
    dx = o["dx"] or a / 20
    b.dx = dx = a / max(6, round(a / dx))  # a whole number of particles across the column
    c0 = o["c0_factor"] * math.sqrt(2 * G * h)
    b.material(rho0=RHO0, c0=c0, gamma=7.0)

    b.obstacle((x0, 0.0), (x0 + w, ho), graded=True)
    around_obstacle = b.obstacle_roi()
    floor_path = BoxSurface(lo=(0.0, 0.0), hi=(x0, 0.0), fill="outside")
    b.tank((0.0, 0.0), (L, H), open_top=False, fine=[around_obstacle, floor_path])
    b.fluid((0.0, 0.0), (a, h), density="hydrostatic", roi=BoxSurface(faces=("+x", "-y", "+y"), fill="inside"))
    if o["bed_depth"] > 0:
        b.fluid((a, 0.0), (L, o["bed_depth"]), density="hydrostatic", roi=around_obstacle)

    nf, obstacle = b.n_fluid, b.rows("obstacle0")
    x_obstacle_front = x0

    def diagnostics(frame):
        x = frame["position"][:nf]
        on_floor = x[:, 1] < 3 * dx
        xo, po = frame["position"][obstacle], frame["pressure"][obstacle]
        front_face = xo[:, 0] < x_obstacle_front + 1.5 * dx
        return {"front_x": float(x[on_floor, 0].max()) if on_floor.any() else float("nan"),
                "obstacle_front_pressure": float(np.mean(po[front_face])),
                "max_speed": float(np.max(np.linalg.norm(frame["velocity"][:nf], axis=1)))}

    # the physics this scene needs and nothing else (delta-SPH only when delta > 0)
    terms = (Continuity(), *([DensityDiffusion()] if o["delta"] > 0 else []), PressureGradient(),
             ArtificialViscosity())
    return b.build(t_end=1.0, alpha=o["alpha"], delta=o["delta"], u_ref=math.sqrt(2 * G * h),
                   terms=terms, diagnostics=diagnostics)
