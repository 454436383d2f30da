"""2D dam break: a water column a wide and ``height`` * a high collapses in a tank (default: Martin & Moyce 1952).

Column [0, a] x [0, H], H = height * a (default 2a), at the left wall of a tank [0, L] x [0, tank_height * H]
(L = tank_length * a, default 5a; tank_height default 1.5), walls of dummy particles (Adami et al. 2012,
no-slip), Tait EOS (gamma = 7), c0 = c0_factor * sqrt(2 g H), g = 9.81. Initial density is hydrostatic (no
pressure shock). Pair scheme (``scheme``): ``riemann`` (the default) is the low-dissipation Riemann-based WCSPH of
Zhang, Hu & Adams (2017, ``physics/riemann.py``): its interface pressure damps approaching pairs and its
interface velocity diffuses the density, so it needs neither artificial viscosity nor delta-SPH;
``standard`` is the seed's scheme (continuity + delta-SPH ``delta`` = 0.1, symmetric pressure + Monaghan
viscosity ``alpha`` = 0.02; the default before session 17). Why the Riemann scheme (docs/validation.md):
Lobovsky's P1 impact pressure (smoothed peak settling at +13 / +17 % at H/60 / H/80, no tension after the
impact; the standard scheme +20 / +49 %, not converging, tension to -1.6 rho g H), the Martin & Moyce front
0.2-0.8 points closer, the wet-bed bore as close (mixed by resolution, both converging), and a cheaper step
(no per-pair power of delta-SPH: 0.73-0.86x the standard run's time). Pressure sensors are the
common ``probes`` option (points on the walls, e.g. the downstream wall x = L). ``shifting="consistent"``
adds the consistent particle shift (Sun et al. 2019) with the delta+-SPH free-surface rule (Sun et al. 2017):
a regular particle distribution instead of the pairing of the unshifted scheme (docs/validation.md,
"Stability over schemes"); off by default (the validated front and P1 figures are without it).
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

Obstacle (``obstacle`` = 'x0,y0,x1,y1', units of a; '' = none): a solid rectangle of wall particles
at dx (block "obstacle0", rows after the tank), corners rounded to the particle grid; it must lie in
the tank, clear of the column (x0 >= 1 or y0 >= height), >= 2 dx on every edge. Diagnostic
``obstacle_penetrated``: fluid particles more than dx/2 inside it. Probes on its faces give the load.
No published 2D obstacle data are in ../shared/reference (docs/validation.md: what is checked).
Wet bed (``wet_bed`` = d/a, 0 = dry): still water [a, L] x [0, d] (whole rows of dx, >= 2, d < H;
minus the obstacle), hydrostatic under its own surface y = d. The dry-bed front is then meaningless
(the bed reaches the far wall); the diagnostic is ``bore_x_over_a``: the foremost x where the depth
(fluid volume per bin of 4 dx, per unit length) exceeds d + (h_m - d)/2, halfway up the bore of
Stoker's (1957) shallow-water solution (``_stoker.py``); ``validate`` then compares its speed with
Stoker's for 4 <= t sqrt(g/H) <= the reflection or the far wall, where the bore h_m - d is >= 2 dx
high (else None: the level would sit in the bins' noise) (``experiments/validate_dam_break_wet.py``:
``--set a=0.6 --set height=0.5 --set wet_bed=0.125 --set tank_length=6.75``, d/H = 0.25).
Graded models (graded > 1) refine the dry-bed surge only: with an obstacle or a bed they are refused.
With obstacle '' and wet_bed 0 the scene is the one above, bit for bit.
"""

from __future__ import annotations

import dataclasses
import math
from typing import TYPE_CHECKING

import numpy as np

from ..checks import ValidationError
from ..geometry import BoxSurface
from . import _dam_break_extras as extras
from ._dam_break_extras import parse_box
from ._options import Option, accepts, positive, preflight, resolve_options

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
    "c0_factor": Option(10.0, float, "c0 = factor * sqrt(2 g H)", lambda v: 2 <= v <= 1e4, "2 <= c0_factor <= 1e4"),
    "alpha": Option(0.02, float, "artificial viscosity alpha (scheme=standard)", lambda v: 0 <= v <= 2, "0..2"),
    "delta": Option(0.1, float, "delta-SPH coefficient (0 = off; scheme=standard)", lambda v: 0 <= v <= 1, "0..1"),
    "shifting": Option("none", str, "particle regularisation: none | consistent (the consistent shift of Sun et al. "
                       "2019 with the delta+-SPH free-surface rule, Ma = 1 / c0_factor; physics/free_surface.py)",
                       lambda v: v in ("none", "consistent"), "none | consistent"),
    "scheme": Option("riemann", str, "pair scheme: standard (continuity + delta-SPH, symmetric pressure + "
                     "artificial viscosity) | riemann (Zhang, Hu & Adams 2017: the low-dissipation Riemann solver "
                     "replaces delta-SPH and the artificial viscosity; physics/riemann.py)",
                     lambda v: v in ("standard", "riemann"), "standard | riemann",
                     legacy="standard"),  # resolved case files from before session 17 ran the standard scheme
    "fine_faces": Option("+x,-y", str, "graded model: column faces kept at dx_min (comma-separated of "
                         "+x,-x,+y,-y, or 'all')", lambda v: _faces(v) is not None,
                         "'all' or a comma-separated subset of +x,-x,+y,-y"),
    "fine_floor": Option(0.0, float, "graded model: the floor wall is at dx_min for x <= fine_floor * a "
                         "(0 = the whole floor)", lambda v: v == 0 or v >= 1, "0 or >= 1"),
    "obstacle": Option("", str, "rectangle 'x0,y0,x1,y1' of wall particles standing in the tank, units of a "
                       "('' = none; e.g. '3,0,3.4,0.5')", accepts(parse_box),
                       "'' or 'x0,y0,x1,y1' with x0 < x1, y0 < y1 (units of a)"),
    "wet_bed": Option(0.0, float, "depth d of still water on the floor downstream of the column, units of a "
                      "(0 = dry bed; d < height)", lambda v: 0 <= v < 10, "0 <= wet_bed < 10 (and < height)"),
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
    if opts["scheme"] == "riemann":  # a resolved case file carries the defaults: only a changed value is refused
        for name in ("alpha", "delta"):
            if name in given and opts[name] != OPTIONS[name].default:
                raise ValidationError(f"{name}: not used with scheme=riemann (its Riemann solver replaces delta-SPH "
                                      "and the artificial viscosity); leave it unset or use scheme=standard")
    a = opts["a"]
    dx = opts["dx"] or a / 25
    H = opts["height"] * a
    bed = min(opts["wet_bed"] / opts["height"], 1.0) * (opts["tank_length"] - 1.0) * a  # the bed's area / H
    preflight("dam_break", opts, [0.0, 0.0], [a + bed, H], dx, length=min(a, H), minimum=6,  # before the solver
              tank=([0.0, 0.0], [opts["tank_length"] * a, opts["tank_height"] * H]))
    from ._builder import SceneBuilder

    b = SceneBuilder("dam_break", OPTIONS, given, dim=2, gravity=[0.0, -G], description=DESCRIPTION)
    n_a = int(round(a / dx))
    b.dx = dx = a / n_a  # the column width is a whole number of particles
    L = round(opts["tank_length"] * n_a) * dx
    extras.check_graded(opts)
    box = extras.obstacle_box(opts, a, dx, L, H)
    d = extras.bed_depth(opts, a, dx, H)
    c0 = opts["c0_factor"] * math.sqrt(2 * G * H)
    faces = _faces(opts["fine_faces"])
    b.material(rho0=RHO0, c0=c0, gamma=GAMMA)
    b.fluid([0.0, 0.0], [a, H], density="hydrostatic", roi=BoxSurface(faces=faces, fill="inside"))
    if d > 0:  # still water under its own free surface y = d
        b.fluid([a, 0.0], [L, d], density="hydrostatic")
    b.tank([0.0, 0.0], [L, opts["tank_height"] * H], open_top=True, fine=_fine_walls(opts, L, H, faces))
    if box is not None:
        b.obstacle(*box, spacing=dx)
    pad = b.layers * float(b.walls[0].spacing.max())
    b.domain([-pad - 0.2 * a, -pad - 0.2 * a], [L + pad + 0.2 * a, max(4.0, opts["tank_height"] + 1.0) * H])
    t_scale = math.sqrt(2 * G / a)
    nf = b.n_fluid
    level = extras.bore_level(d, H) if d > 0 else None

    def diagnostics(frame):
        x = frame["position"][:nf]
        out = {"T": frame["time"] * t_scale,
               "column_height_over_a": float(x[x[:, 0] < 2 * dx, 1].max(initial=0.0) + 0.5 * dx) / a}
        if d > 0:
            vol = frame["mass"][:nf] / frame["density"][:nf]
            out["bore_x_over_a"] = extras.bore_front(x, vol, L=L, dx=dx, level=level) / a
        else:
            on_floor = x[:, 1] < 3 * dx
            out["front_Z_over_a"] = float(x[on_floor, 0].max() + 0.5 * dx) / a if on_floor.any() else float("nan")
        if box is not None:
            out["obstacle_penetrated"] = float(extras.penetrated(x, *box, dx))
        return out

    def validate(path):
        from ..io.hdf5 import read_diagnostics

        if d > 0:  # Stoker (1957): the bore speed after the collapse, where the bore is >= 2 dx high
            if box is not None or not extras.bore_resolved(d, H, dx):  # Stoker has no obstacle in the channel
                return None
            dg = read_diagnostics(path)
            return extras.bore_speed_error(dg["time"], dg["bore_x_over_a"] * a, a=a, H=H, d=d, L=L, g=G)
        if opts["height"] != 2.0 or box is not None:  # Martin & Moyce measured the n^2 = 2 column, no obstacle
            return None
        dg = read_diagnostics(path)
        return surge_front_error(dg["T"], dg["front_Z_over_a"], t_max=3.0)

    shift = 1.0 / opts["c0_factor"] if opts["shifting"] == "consistent" else 0.0  # Ma = U_ref / c0
    standard = opts["scheme"] == "standard"  # the Riemann scheme reads neither coefficient: stored as 0
    scene = b.build(t_end=3.2 / t_scale, alpha=opts["alpha"] if standard else 0.0,
                    delta=opts["delta"] if standard else 0.0, u_ref=math.sqrt(2 * G * H),
                    shifting=shift, terms=_terms(opts), diagnostics=diagnostics,
                    validate=validate)
    from ._scene import DISORDER_SLACK  # the collapse disorders the lattice: K = 30, not 25 (no reallocation)

    return dataclasses.replace(scene, neighbor_slack=DISORDER_SLACK)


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
    """Continuity (+ delta-SPH when delta > 0), pressure gradient, Monaghan viscosity (+ the consistent shift
    with the free-surface rule when ``shifting`` is "consistent"); scheme=riemann: the two Riemann terms."""
    from ..physics import ArtificialViscosity, Continuity, DensityDiffusion, PressureGradient
    from ..physics.ale import ale_shifting_terms
    from ..physics.riemann import RiemannContinuity, RiemannPressureGradient

    shift = ale_shifting_terms(free_surface=True) if opts["shifting"] == "consistent" else ()
    if opts["scheme"] == "riemann":
        return (RiemannContinuity(), RiemannPressureGradient(), *shift)
    return (Continuity(), *([DensityDiffusion()] if opts["delta"] > 0 else []), PressureGradient(),
            ArtificialViscosity(), *shift)
