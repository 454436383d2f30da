"""2D dam break: a water column a wide and ``height`` * a high collapses in a tank (default: Martin & Moyce 1952).

Column [0, a] x [0, H], H = height * a (default 2a), at the left wall of a tank [0, L] x [0, tank_height * H]
(L = tank_length * a, default 5a; tank_height default 1.5), walls of dummy particles (Adami et al. 2012,
no-slip), Tait EOS (gamma = 7), c0 = c0_factor * sqrt(2 g H), artificial viscosity alpha = 0.02,
delta-SPH 0.1, g = 9.81. Initial density is hydrostatic (no pressure shock). Pressure sensors are the
common ``probes`` option (points on the walls, e.g. the downstream wall x = L).
Validation (height = 2 only): surge front Z/a against T = t sqrt(2 g / a) for T <= 3
(``../shared/reference/03_dam_break/martin_moyce_1952_surge_front_a2.25in_n2_2.csv``, a = 2.25 in = 0.05715 m).
Default dx = a/25, t_end = 3.2 / sqrt(2 g / a).
Other experiments as options (``experiments/validate_lobovsky.py`` runs the first):
  Lobovsky et al. (2014), H = 300 mm: ``--set a=0.6 --set height=0.5 --set tank_length=2.68333
  --set tank_height=2 --set probes="1.61,0.003;1.61,0.03;1.61,0.08"`` (sensors P1, P3, P4);
  Buchner (2002) / Colagrossi & Landrini (2003), H = 0.6 m: ``--set a=1.2 --set height=0.5
  --set tank_length=2.68333 --set tank_height=3 --set probes="3.22,0.12"`` (the sensor at 0.2 H).

Graded model (``graded`` = R > 1; dx is then dx_min): the region of interest is what the surge
front needs. The measured quantity is the front Z(t), the foremost fluid particle on the floor, so
the fine particles are
  * in the column: the faces listed in ``fine_faces`` (default ``+x,-y``: the front face, which
    becomes the surge tip, and the bottom face, which slides along the floor; their common edge is
    the toe); the spacing grows inwards by ``growth`` per layer to R dx (``BoxSurface``);
  * in the walls: the floor from x = 0 to ``fine_floor`` * a (default: the whole floor), the path of
    the surge; the walls coarsen with the distance from that segment (the left and right walls
    upwards from the floor, the floor beyond it) by the same law, and where the column's
    ``-x`` face is fine the left wall is fine up to 2a as well. Each wall particle has its own
    spacing, h and mass, and the wall is ``layers`` of its own spacing deep (``graded_tank_walls``).
A run to T <= 2.6 (``experiments/cost_accuracy.py``) never has fluid past x = 3.4a, so it sets
fine_floor = 4; the tank itself (5a x 3a) is the same for every model.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from ..geometry import BoxSurface
from ._options import Option, positive, preflight, resolve_options

if TYPE_CHECKING:
    from ._scene import Scene

DESCRIPTION = "2D dam break, column a x 2a (Martin & Moyce 1952); surge front vs experiment"

OPTIONS = {
    "a": Option(0.05715, float, "column width a [m] (height: the option height, default 2a)", positive, "> 0"),
    "height": Option(2.0, float, "column height in units of a (2: Martin & Moyce n^2 = 2; 0.5: the 2H x H column "
                     "of Buchner and Lobovsky et al.)", lambda v: 0.1 <= v <= 10, "0.1 <= height <= 10"),
    "tank_length": Option(5.0, float, "tank length in units of a", lambda v: v >= 1.5, ">= 1.5"),
    "tank_height": Option(1.5, float, "tank wall height in units of the column height", lambda v: 1 <= v <= 10,
                          "1 <= tank_height <= 10"),
    "c0_factor": Option(10.0, float, "c0 = factor * sqrt(2 g 2a)", lambda v: v >= 2, ">= 2"),
    "alpha": Option(0.02, float, "artificial viscosity alpha", lambda v: 0 <= v <= 2, "0..2"),
    "delta": Option(0.1, float, "delta-SPH coefficient (0 = off)", lambda v: 0 <= v <= 1, "0..1"),
    "fine_faces": Option("+x,-y", str, "graded model: column faces kept at dx_min (comma-separated of "
                         "+x,-x,+y,-y, or 'all')", lambda v: _faces(v) is not None,
                         "'all' or a comma-separated subset of +x,-x,+y,-y"),
    "fine_floor": Option(0.0, float, "graded model: the floor wall is at dx_min for x <= fine_floor * a "
                         "(0 = the whole floor)", lambda v: v == 0 or v >= 1, "0 or >= 1"),
}


def _faces(v: str):
    """'all' or a tuple of face names from a comma-separated string (None if invalid)."""
    if v.strip() == "all":
        return "all"
    faces = tuple(f.strip() for f in v.split(",") if f.strip())
    if not faces or len(set(faces)) != len(faces) or not set(faces) <= {"+x", "-x", "+y", "-y"}:
        return None
    return faces


G = 9.81
RHO0 = 1000.0
GAMMA = 7.0
REFERENCE = "03_dam_break/martin_moyce_1952_surge_front_a2.25in_n2_2.csv"


def build(**given) -> Scene:
    opts = resolve_options("dam_break", OPTIONS, given)
    a = opts["a"]
    dx = opts["dx"] or a / 25
    H = opts["height"] * a
    preflight("dam_break", opts, [0.0, 0.0], [a, H], dx, length=min(a, H), minimum=6,  # before the solver loads
              tank=([0.0, 0.0], [opts["tank_length"] * a, opts["tank_height"] * H]))
    from ._builder import SceneBuilder

    b = SceneBuilder("dam_break", OPTIONS, given, dim=2, gravity=[0.0, -G], description=DESCRIPTION)
    n_a = int(round(a / dx))
    b.dx = dx = a / n_a  # the column width is a whole number of particles
    L = round(opts["tank_length"] * n_a) * dx
    c0 = opts["c0_factor"] * math.sqrt(2 * G * H)
    faces = _faces(opts["fine_faces"])
    b.material(rho0=RHO0, c0=c0, gamma=GAMMA)
    b.fluid([0.0, 0.0], [a, H], density="hydrostatic", roi=BoxSurface(faces=faces, fill="inside"))
    b.tank([0.0, 0.0], [L, opts["tank_height"] * H], open_top=True, fine=_fine_walls(opts, L, H, faces))
    pad = b.layers * float(b.walls[0].spacing.max())
    b.domain([-pad - 0.2 * a, -pad - 0.2 * a], [L + pad + 0.2 * a, max(4.0, opts["tank_height"] + 1.0) * H])
    t_scale = math.sqrt(2 * G / a)
    nf = b.n_fluid

    def diagnostics(frame):
        x = frame["position"][:nf]
        on_floor = x[:, 1] < 3 * dx
        front = float(x[on_floor, 0].max() + 0.5 * dx) if on_floor.any() else float("nan")
        return {"front_Z_over_a": front / a, "T": frame["time"] * t_scale,
                "column_height_over_a": float(x[x[:, 0] < 2 * dx, 1].max(initial=0.0) + 0.5 * dx) / a}

    def validate(path):
        from ..io.hdf5 import read_diagnostics

        if opts["height"] != 2.0:  # Martin & Moyce measured the n^2 = 2 column only
            return None
        d = read_diagnostics(path)
        return surge_front_error(d["T"], d["front_Z_over_a"], t_max=3.0)

    return b.build(t_end=3.2 / t_scale, alpha=opts["alpha"], delta=opts["delta"], u_ref=math.sqrt(2 * G * H),
                   terms=_terms(opts), diagnostics=diagnostics,
                   validate=validate)


def _fine_walls(opts: dict, L: float, H: float, faces):
    """Where the graded walls are at dx_min: the floor segment the surge runs along (and the left
    wall up to the column height where the column's -x face is fine); the walls coarsen with the
    distance from these by the fluid's layer law."""
    a = opts["a"]
    x_fine = L if opts["fine_floor"] == 0 else min(L, opts["fine_floor"] * a)
    rois = [BoxSurface(lo=(0.0, 0.0), hi=(x_fine, 0.0), fill="outside")]
    if faces == "all" or "-x" in faces:
        rois.append(BoxSurface(lo=(0.0, 0.0), hi=(0.0, H), fill="outside"))
    return rois


REFERENCE_ALT = "03_dam_break/martin_moyce_1952_surge_front_alt_digitisation_tsqrtg_over_a.csv"


def reference_front(which: str = "primary"):
    """(T, Z/a) of Martin & Moyce (1952), a = 2.25 in, n^2 = 2, with T = t sqrt(2 g / a).

    ``which="primary"``: the PySPH digitisation of Fig. 3 (``REFERENCE``); ``"alt"``: the
    jax-sph / TrixiParticles digitisation, given in t sqrt(g / a) and converted here (T = sqrt(2) t').
    """
    from ..reference import read

    if which == "alt":
        cols = read(REFERENCE_ALT)
        return cols["t_sqrt_g_over_a"] * math.sqrt(2.0), cols["Z_over_a"]
    if which != "primary":
        raise ValueError(f"which: must be 'primary' or 'alt', got {which!r}")
    cols = read(REFERENCE)
    return cols["T_t_sqrt_2g_over_a"], cols["Z_over_a"]


def surge_front_error(T_sim, Z_sim, *, t_max: float = 3.0) -> dict:
    """Front errors (Z_sim - Z_exp) / Z_exp at the experiment's times T <= t_max.

    front_mean_rel_error / front_max_rel_error: mean and max of |.| against the primary digitisation;
    front_mean_signed_rel_error: the signed mean (> 0: the simulated front leads the experiment);
    the same three with suffix ``_alt`` against the second digitisation.
    """
    out = {}
    for which, suffix in (("primary", ""), ("alt", "_alt")):
        T_ref, Z_ref = reference_front(which)
        sel = T_ref <= min(t_max, float(np.max(T_sim)))
        if not sel.any():
            out.update({f"front_mean_rel_error{suffix}": float("nan"), f"front_max_rel_error{suffix}": float("nan"),
                        f"front_mean_signed_rel_error{suffix}": float("nan"), f"n_points{suffix}": 0})
            continue
        Z_at = np.interp(T_ref[sel], T_sim, Z_sim)
        rel = (Z_at - Z_ref[sel]) / Z_ref[sel]
        out.update({f"front_mean_rel_error{suffix}": float(np.abs(rel).mean()),
                    f"front_max_rel_error{suffix}": float(np.abs(rel).max()),
                    f"front_mean_signed_rel_error{suffix}": float(rel.mean()), f"n_points{suffix}": int(sel.sum())})
    return out


def _terms(opts: dict) -> tuple:
    """Continuity (+ delta-SPH when delta > 0), pressure gradient, Monaghan viscosity."""
    from ..physics import ArtificialViscosity, Continuity, DensityDiffusion, PressureGradient

    return (Continuity(), *([DensityDiffusion()] if opts["delta"] > 0 else []), PressureGradient(),
            ArtificialViscosity())
