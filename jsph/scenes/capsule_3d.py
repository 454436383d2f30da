"""3D space capsule (Apollo-like command module) entering calm water, free 6-DOF.

Geometry (documented approximation of the Apollo CM): heat shield = spherical segment of radius 4.69 m over
the maximum diameter 3.91 m (depth 0.427 m), conical afterbody of half-angle 33 deg cut at a radius of
0.4 m (2.39 m high); no shoulder torus, no tunnel. Centre of mass 0.318 m above and 0.142 m off the axis
in the maximum-diameter plane (the COG of the published SPH set-up, assumed to be given in that frame).
Pitch = rotation about +y (deg). The lowest point of the heat shield touches the free surface at t = 0,
moving with (vx, 0, -V). Pool ``pool`` x ``pool`` m, ``depth`` deep (open top), dummy-particle walls and
capsule (Adami et al. 2012), Tait EOS, hydrostatic start, delta-SPH, Monaghan viscosity.

``setup`` = "seed": the source study's capsule, 3300 kg at 9.5 m/s, pitch 0; "aquagpusph": the published
SPH case (``../shared/reference/04_wedge_entry/apollo_capsule_aquagpusph_setup_and_peaks.txt``: 3900 kg,
inertia 5560/5270/4180 kg m^2, 9.88 m/s, pitch -12 deg, 16 m x 16 m pool 8 m deep at 0.16 m spacing)
compared with its peak accelerations (5.9 g horizontal, 33.5 g vertical, 168 rad/s^2); the seed set-up
uses the same inertia scaled by the mass ratio. ``mass``, ``speed``, ``pitch`` override the set-up's
values when set. Validation figures: the peaks of the hydrodynamic acceleration in g (``acc_z_g_peak``,
``acc_x_g_peak``, from ``/diagnostics/body_force``) and of the pitch acceleration ``alpha_y_peak``
(rad/s^2, T_y / I_yy). Default dx = 0.25 m, pool 10 m, depth 5 m,
t_end = 0.12 s. Graded models (``graded`` = R > 1): dx under the capsule (0.75 D either side, 0.5 D deep),
R dx elsewhere.
"""

from __future__ import annotations

import dataclasses
import math
from typing import TYPE_CHECKING

import numpy as np

from ..geometry import BoxSurface
from ._options import Option, preflight, resolve_options

if TYPE_CHECKING:
    from ._scene import Scene

DESCRIPTION = "3D Apollo-like capsule entering water, free 6-DOF; peak accelerations vs published SPH"

G = 9.81
SETUPS = {"seed": {"mass": 3300.0, "speed": 9.5, "pitch": 0.0},
          "aquagpusph": {"mass": 3900.0, "speed": 9.88, "pitch": -12.0}}
INERTIA_3900 = (5560.0, 5270.0, 4180.0)
PEAKS = {"acc_x_g": 5.9, "acc_z_g": 33.5, "alpha_y": 168.0}  # published SPH peaks (aquagpusph set-up)

OPTIONS = {
    "setup": Option("seed", str, "seed (3300 kg, 9.5 m/s, pitch 0) | aquagpusph (3900 kg, 9.88 m/s, -12 deg)",
                    lambda v: v in SETUPS, "seed | aquagpusph"),
    "mass": Option(0.0, float, "capsule mass [kg] (0: the setup's)", lambda v: v >= 0, ">= 0"),
    "speed": Option(0.0, float, "vertical entry speed [m/s] (0: the setup's)", lambda v: v >= 0, ">= 0"),
    "pitch": Option(float("nan"), float, "pitch angle about +y [deg] (nan: the setup's)",
                    lambda v: math.isnan(v) or abs(v) <= 45, "-45..45 (or nan)"),
    "vx": Option(0.0, float, "horizontal entry velocity [m/s] (Apollo design range 0-15.5)", lambda v: abs(v) <= 30,
                 "-30..30"),
    "pool": Option(10.0, float, "pool width and length [m]", lambda v: v >= 6, ">= 6"),
    "depth": Option(5.0, float, "water depth [m]", lambda v: v >= 2, ">= 2"),
    "c0_factor": Option(12.0, float, "c0 = factor * entry speed", lambda v: 5 <= v <= 1e4, "5 <= c0_factor <= 1e4"),
    "alpha": Option(0.02, float, "artificial viscosity alpha", lambda v: 0 <= v <= 2, "0..2"),
    "delta": Option(0.1, float, "delta-SPH coefficient (0 = off)", lambda v: 0 <= v <= 1, "0..1"),
}


@dataclasses.dataclass(frozen=True)
class CapsuleShape:
    """Inside test of the capsule in its body frame (origin: the centre of mass ``com`` of the geometry frame,
    whose origin is the centre of the maximum-diameter plane, z up the axis)."""

    radius: float = 1.955
    shield_radius: float = 4.69
    cone_half_angle: float = 33.0
    top_radius: float = 0.4
    com: tuple = (-0.142, 0.0, 0.318)

    @property
    def shield_depth(self) -> float:
        return self.shield_radius - math.sqrt(self.shield_radius**2 - self.radius**2)

    @property
    def cone_height(self) -> float:
        return (self.radius - self.top_radius) / math.tan(math.radians(self.cone_half_angle))

    def bounds(self):
        """(lo, hi) of the body-frame box holding the capsule."""
        c = np.asarray(self.com)
        return (np.array([-self.radius, -self.radius, -self.shield_depth]) - c,
                np.array([self.radius, self.radius, self.cone_height]) - c)

    def __call__(self, p):
        q = np.asarray(p, np.float64) + np.asarray(self.com)
        r2 = q[:, 0] ** 2 + q[:, 1] ** 2
        z = q[:, 2]
        zc = self.shield_radius - self.shield_depth
        shield = (z <= 0) & (z >= -self.shield_depth) & (r2 + (z - zc) ** 2 <= self.shield_radius**2)
        cone = (z > 0) & (z <= self.cone_height) & (
            np.sqrt(r2) <= self.radius - z * math.tan(math.radians(self.cone_half_angle)))
        return shield | cone


def _quaternion_y(deg: float) -> np.ndarray:
    a = math.radians(deg)
    return np.array([math.cos(a / 2), 0.0, math.sin(a / 2), 0.0])


def _lowest_offset(shape: CapsuleShape, q: np.ndarray) -> float:
    """z of the lowest point of the turned heat shield relative to the centre of mass."""
    from ._bodies import _rotation

    rr, ph = np.meshgrid(np.linspace(0, shape.radius, 80), np.linspace(0, 2 * np.pi, 181))
    zc = shape.shield_radius - shape.shield_depth
    z = zc - np.sqrt(shape.shield_radius**2 - rr**2)
    pts = np.stack([rr * np.cos(ph), rr * np.sin(ph), z], -1).reshape(-1, 3) - np.asarray(shape.com)
    return float((pts @ _rotation(q).T)[:, 2].min())


def build(**given) -> Scene:
    opts = resolve_options("capsule_3d", OPTIONS, given)
    setup = SETUPS[opts["setup"]]
    mass = opts["mass"] or setup["mass"]
    speed = opts["speed"] or setup["speed"]
    pitch = setup["pitch"] if math.isnan(opts["pitch"]) else opts["pitch"]
    dx = opts["dx"] or 0.25
    L, D = opts["pool"], opts["depth"]
    shape = CapsuleShape()
    preflight("capsule_3d", opts, [0.0, 0.0, 0.0], [L, L, D], dx, length=2 * shape.radius, minimum=6,
              tank=([0.0, 0.0, 0.0], [L, L, D + 2.0]))
    from ._builder import SceneBuilder

    b = SceneBuilder("capsule_3d", OPTIONS, given, dim=3, gravity=[0.0, 0.0, -G], description=DESCRIPTION)
    b.dx = dx
    b.material(rho0=1000.0, c0=opts["c0_factor"] * max(speed, math.hypot(opts["vx"], 0.0), math.sqrt(G * 2)))
    xc = 0.5 * L
    if b.graded > 1.0:
        n_half, n_deep = int(round(0.75 * 2 * shape.radius / dx)), int(round(shape.radius / dx))
        zlo = np.array([xc - n_half * dx, xc - n_half * dx, D - n_deep * dx])
        zhi = np.array([xc + n_half * dx, xc + n_half * dx, D])
        b.fluid([0.0, 0.0, 0.0], [L, L, D], density="hydrostatic", roi=BoxSurface(lo=zlo, hi=zhi, fill="outside"))
        b.fluid(zlo, zhi, density="hydrostatic", surface=D, uniform=True)
    else:
        b.fluid([0.0, 0.0, 0.0], [L, L, D], density="hydrostatic")
    # graded: the fluid is coarse along every wall, so are the walls (fine walls would give the coarse
    # fluid beside them (h_ij / dx)^3 ~ 10x the neighbours and widen everyone's list)
    wall_dx = b.coarse_wall_spacing([0.0, 0.0, 0.0], [L, L, D + 1.0]) if b.graded > 1.0 else dx
    b.tank([0.0, 0.0, 0.0], [L, L, D + 1.0], open_top=True, spacing=wall_dx)
    q = _quaternion_y(pitch)
    com = np.array([xc, xc, D - _lowest_offset(shape, q)])
    inertia = np.diag(INERTIA_3900) * mass / 3900.0
    lo, hi = shape.bounds()
    b.solid(shape, lo, hi, mass=mass, inertia=inertia, position=com, orientation=q, velocity=(opts["vx"], 0.0, -speed))
    pad = b.layers * dx + 0.05 * L
    b.domain([-pad, -pad, -pad], [L + pad, L + pad, D + 6.0 + pad])
    i_yy = float(inertia[1, 1])

    def validate(path):
        from ..io.hdf5 import read_diagnostics

        d = read_diagnostics(path)
        f, tq = d["body_force"][:, 0], d["body_torque"][:, 0]
        out = {"acc_x_g_peak": float(np.max(np.abs(f[:, 0]))) / (mass * G),
               "acc_z_g_peak": float(np.max(f[:, 2])) / (mass * G),
               "alpha_y_peak": float(np.max(np.abs(tq[:, 1]))) / i_yy,
               "n_penetrated_max": int(np.max(d["n_penetrated"])) if "n_penetrated" in d else -1}
        if opts["setup"] == "aquagpusph":
            out.update({f"{k}_published": v for k, v in PEAKS.items()})
        return out

    return b.build(t_end=0.12, alpha=opts["alpha"], delta=opts["delta"], u_ref=speed, terms=_terms(opts),
                   validate=validate)


def _terms(opts: dict) -> tuple:
    from ..physics import ArtificialViscosity, Continuity, DensityDiffusion, PressureGradient

    return (Continuity(), *([DensityDiffusion()] if opts["delta"] > 0 else []), PressureGradient(),
            ArtificialViscosity())
