"""The bubble scenes' common builder: a closed box of liquid (material 0) with light-phase spheres
(material 1) inside, surface tension, per-material EOS and viscosity (``scheme.multiphase_stages``).

Sound speeds (weakly compressible, Colagrossi & Landrini 2003; Grenier et al. 2009): the liquid's c0 defaults
to 10 sqrt(g H) (H the box height: density variations of the hydrostatic column ~1 %); the light phase's
to the value that gives both phases the same Tait stiffness B = rho0 c0^2 / gamma,
c_light = c0 sqrt(rho_liquid gamma_light / (rho_light gamma_liquid)) (Grenier's 14 vs 198 sqrt(gH) at
1000:1, the set-up of GPUSPH's Bubble problem, ``../shared/reference/02_bubble_sph_1000``). The light phase
must be that stiff: as the bubble rises the pressure round it drops by rho g (rise), and its volume grows by
that over rho_light c_light^2. Initial state: hydrostatic liquid pressure rho g (H - y), the light phase at
the pressure of its centre plus the Laplace jump sigma (d - 1)/r (a quiet start), densities from each EOS.
Background pressure (both phases, the same, so the interface is balanced): ``BubbleCase.background`` rho_liquid
g H. 0.1 for the 10:1 cases (TC1 at r0/dx = 10: with rho g H the lattice error of the background term held the
rise velocity at 0.10 by t = 0.5 against the reference 0.20; with 0.1 rho g H, 0.18 at t = 0.58; with none, the
top of the box is at p ~ 0 and open to the tensile instability); 1.0 at 1000:1 (hysing_tc2, bubble_2d,
double_bubble_3d: with 0.1 the sparse light phase thins out and mixes with the liquid from t ~ 1 and TC2 stops
on the density check at t = 2.76; with rho g H it stays compact longer and TC2 reaches t = 3, docs/multiphase.md).
``datum="bubble"`` (hysing_tc1's default since session 24, with the shift and the rotation-free viscous stress,
``BubbleCase.viscous_stress / datum / shifting``) moves the pressure's zero to the bubbles' starting height.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from ._options import Option, positive, preflight, resolve_options

GAMMA_LIQUID, GAMMA_LIGHT = 7.0, 1.4


@dataclasses.dataclass(frozen=True)
class BubbleCase:
    """A bubble scene's fixed set-up: box [0, size], bubble centres and radius, default physics."""

    name: str
    dim: int
    size: tuple
    centres: tuple
    radius: float
    rho: tuple
    mu: tuple
    sigma: float
    g: float
    t_end: float
    free_slip_axes: tuple  # side walls (Hysing: free slip on the vertical walls)
    path_top: float  # top of the refined rise path of graded models
    resolution: float  # default r0 / dx
    description: str
    periodic: bool = False
    #: the default background pressure of both phases, as a fraction of rho_liquid g H (module docstring)
    background: float = 0.1
    #: the defaults of the options viscous_stress, datum and shifting (docs/multiphase.md, "Viscous stress and
    #: pressure datum": hysing_tc1 and hysing_tc2 are validated with rotation_free / bubble / 0.05, bubble_2d
    #: is hysing_tc2's set-up; the others keep the Laplacian form with the datum at the top, as validated before)
    viscous_stress: str = "laplacian"
    datum: str = "top"
    shifting: float = 0.0


def _fraction(f: float) -> str:
    """'0.1 ' for 0.1, '' for 1 (the option text's factor of rho_liquid g H)."""
    return "" if f == 1.0 else f"{f:g} "


def options_for(case: BubbleCase) -> dict:
    """The documented options of a bubble scene (defaults from ``case``)."""
    return {
        "rho_liquid": Option(float(case.rho[0]), float, "liquid density (material 0) [kg/m^3]", positive, "> 0"),
        "rho_light": Option(float(case.rho[1]), float, "bubble density (material 1) [kg/m^3]", positive, "> 0"),
        "mu_liquid": Option(float(case.mu[0]), float, "liquid dynamic viscosity [Pa s]", lambda v: v >= 0, ">= 0"),
        "mu_light": Option(float(case.mu[1]), float, "bubble dynamic viscosity [Pa s]", lambda v: v >= 0, ">= 0"),
        "sigma": Option(float(case.sigma), float, "surface tension [N/m] (0 = none)", lambda v: v >= 0, ">= 0"),
        "g": Option(float(case.g), float, "gravity [m/s^2], downwards", lambda v: v >= 0, ">= 0"),
        "radius": Option(float(case.radius), float, "bubble radius r0 [m]", positive, "> 0"),
        "c0": Option(0.0, float, "liquid sound speed (0: 10 sqrt(g H), or 10 sqrt(sigma/(rho r0)) without gravity)",
                     lambda v: v >= 0, ">= 0"),
        "c0_light": Option(0.0, float, "bubble sound speed (0: the same Tait stiffness as the liquid)",
                           lambda v: v >= 0, ">= 0"),
        "background": Option(-1.0, float, f"background pressure of both phases (-1: {_fraction(case.background)}"
                             "rho_liquid g H, or sigma/r0 without gravity)", lambda v: v >= 0 or v == -1, ">= 0 or -1"),
        "datum": Option(case.datum, str, "where the liquid's pressure is the background pressure: top (the box's top, "
                        "p > 0 everywhere) | bubble (the bubbles' mean starting height, with background 0 unless "
                        "given: the pair form's error from the absolute pressure, ~p / (rho h), is smallest at "
                        "the interface; tension above it, so use it with shifting > 0; docs/multiphase.md)",
                        lambda v: v in ("top", "bubble"), "top | bubble"),
        "shifting": Option(float(case.shifting), float, "delta+-SPH particle shifting Ma (Sun et al. 2017, physics/shifting.py; "
                           "0 = off): keeps the particles regular where the pressure is low or negative",
                           lambda v: 0 <= v <= 0.5, "0..0.5"),
        "quiet_start": Option(True, bool, "start the bubble at its Laplace pressure (False: at the liquid's, so the "
                              "jump must develop)"),
        "formulation": Option("multiphase", str, "multiphase (Hu & Adams 2006 pressure and viscosity, same-phase "
                              "delta-SPH) | single (the single-phase terms applied across the interface)",
                              lambda v: v in ("multiphase", "single"), "multiphase | single"),
        "wall_phases": Option("together", str, "wall state: together (one state from all fluid neighbours: the "
                              "same where only one phase meets a wall, as in these bubble cases) | per_phase "
                              "(Adami's extrapolation per neighbouring phase: each phase sees the walls as its own "
                              "fluid, pressure line, density and viscosity; for interfaces that meet a wall; ~1.15x "
                              "per step)", lambda v: v in ("per_phase", "together"), "together | per_phase"),
        "viscosity_mean": Option("harmonic", str, "pair viscosity across the interface: harmonic (Hu & Adams 2006) "
                                 "| arithmetic", lambda v: v in ("harmonic", "arithmetic"), "harmonic | arithmetic"),
        "viscous_stress": Option(case.viscous_stress, str, "viscous stress of the multiphase terms: laplacian "
                                 "(div(mu grad v), Hu & Adams 2006) | full (div(mu (grad v + grad v^T)) as the "
                                 "Laplacian form plus its transposed part, two passes) | rotation_free (the same "
                                 "stress in one pass: exact for a rigid rotation and, with the harmonic mean, for "
                                 "layered shear; physics/viscous_stress.py; the velocity gradient shares the "
                                 "colour stage)", lambda v: v in ("laplacian", "full", "rotation_free"),
                                 "laplacian | full | rotation_free"),
        "volumes": Option("product", str, "pair volume weights of the multiphase pressure and viscosity: product "
                          "(2 V_i V_j) | squares (V_i^2 + V_j^2, Hu & Adams 2006): the same where neighbours have "
                          "one volume (uniform models); on graded models the squares weigh a coarser neighbour "
                          "V_j^2 / V_i, not V_j (physics/multiphase.py)",
                          lambda v: v in ("product", "squares"), "product | squares"),
        "delta": Option(0.1, float, "delta-SPH coefficient, within each phase (0 = off)", lambda v: 0 <= v <= 1,
                        "0..1"),
        "alpha": Option(0.0, float, "artificial viscosity alpha, within each phase", lambda v: 0 <= v <= 2, "0..2"),
        "sides": Option("walls", str, "side walls: walls (free slip, as Hysing: dummy particles whose ghost "
                        "velocity is the fluid's own, Adami et al. 2012) | symmetric (periodic side axes: for a "
                        "bubble centred between the side walls the planes of symmetry, i.e. exact free slip) | "
                        "no_slip (dummy walls with the no-slip ghost velocity, as the top and bottom ones)",
                        lambda v: v in ("walls", "symmetric", "no_slip"), "walls | symmetric | no_slip"),
        "side_push": Option("normal", str, "pressure of the free-slip side walls on the fluid: normal (their "
                            "uniform-pressure part along the wall's normal only: no push of their lattice along "
                            "the wall; the pressure difference's part, the fluid's own gradient, along every axis) "
                            "| full (the dummy particles' own pair force)",
                            lambda v: v in ("normal", "full"), "normal | full"),
        "path_top": Option(float(case.path_top), float, "graded models: top of the refined rise path [m]",
                           positive, "> 0"),
        "path_width": Option(1.3, float, "graded models: half-width of the refined rise path, in bubble radii "
                             "(its bottom is 0.4 r0 below the lowest bubble)", lambda v: v >= 1.0, ">= 1"),
    }


def _boundaries(b, case: BubbleCase, opts: dict, lo, hi, centres, dx: float, roi) -> tuple:
    """Walls (or periodic axes) of the box [lo, hi]; returns the free-slip regions of ``WallBoundary``."""
    dim, size, r0 = case.dim, hi - lo, opts["radius"]
    if case.periodic:
        b.domain(lo, hi, periodic=(True,) * dim)
        return ()
    if opts["sides"] == "symmetric" and case.free_slip_axes:
        side = check_symmetric_sides(case, size, centres, dx, b.graded)
        periodic = tuple(a in side for a in range(dim))
        b.tank(lo, hi, open_top=False, open_axes=side)
        pad = (b.layers + 2) * dx + 2.0 * r0
        b.domain([lo[a] if periodic[a] else lo[a] - pad for a in range(dim)],
                 [hi[a] if periodic[a] else hi[a] + pad for a in range(dim)], periodic=periodic)
        return ()
    if b.graded > 1.0:
        b.tank(lo, hi, open_top=False, fine=[roi])
    else:
        b.tank(lo, hi, open_top=False)
    if opts["sides"] == "no_slip":
        return ()
    return tuple((a, 0.0, float(size[a])) for a in case.free_slip_axes)


def rise_path_patch(p_lo, p_hi, size, dx: float):
    """The uniform patch [p_lo, p_hi] of a graded bubble box [0, size] made tileable by its lattice, axis by
    axis: a whole number of dx wide (the lattice would leave the remainder empty: a gap in the fluid, and in
    the walls that continue it), and each edge on a face of the box or at least dx from it (no slab thinner
    than a cell between patch and wall). An edge closer than dx to a face moves onto it; the patch then grows
    upwards to whole cells, or, where that would end within dx of the top face, from that face down."""
    p_lo, p_hi = np.asarray(p_lo, float).copy(), np.asarray(p_hi, float).copy()
    tol = 1e-9 * float(np.max(size))
    for a in range(len(size)):
        lo, hi = (0.0 if p_lo[a] < dx else p_lo[a]), (size[a] if size[a] - p_hi[a] < dx else p_hi[a])
        top = lo + np.ceil((hi - lo) / dx - 1e-6) * dx
        if top > size[a] - dx + tol and abs(top - size[a]) > tol:  # grow down from the top face instead
            hi = size[a]
            lo = hi - np.ceil((hi - lo) / dx - 1e-6) * dx
            if lo < dx - tol and abs(lo) > tol:
                raise ValueError(f"dx: the graded model's uniform rise-path patch spans the box along axis {a} "
                                 f"({size[a]:g} m), not a whole number of dx = {dx:g}: give dx = {size[a]:g}/n, "
                                 f"or a narrower path_width / lower path_top")
            top = hi
        p_lo[a], p_hi[a] = max(lo, 0.0), top
    return p_lo, p_hi


def check_symmetric_sides(case: BubbleCase, size, centres, dx: float, graded: float) -> tuple:
    """The side axes of ``sides="symmetric"`` after checking that periodic side axes are the free-slip walls'
    exact equivalent: every bubble centred between the side walls (then x = 0 and x = W are planes of
    symmetry of the periodic flow: zero normal velocity and zero shear, Hysing's free slip), a uniform
    model, and a whole number of lattice rows across each side axis (no gap at the periodic seam)."""
    side = tuple(int(a) for a in case.free_slip_axes)
    for a in side:
        off = np.abs(centres[:, a] - 0.5 * size[a])
        if np.any(off > 1e-9 * size[a]):
            raise ValueError(f"sides: 'symmetric' needs every bubble centred between the side walls (axis {a} at "
                             f"{0.5 * size[a]:g}); got {centres[:, a].tolist()}: use sides=walls")
        rows = size[a] / dx
        if abs(rows - round(rows)) > 1e-6 * rows:
            raise ValueError(f"dx: sides='symmetric' makes axis {a} periodic, so {size[a]:g} / dx must be a whole "
                             f"number; got {rows:.4g} (e.g. dx = {size[a] / max(round(rows), 1):.6g})")
    if graded > 1.0:
        raise ValueError("sides: 'symmetric' is for uniform models (a graded fill does not match across the "
                         "periodic seam); use sides=walls with --graded")
    return side


def liquid_sound_speed(opts: dict, case: BubbleCase) -> float:
    H = case.size[-1]
    if opts["c0"] > 0:
        return opts["c0"]
    if opts["g"] > 0:
        return 10.0 * math.sqrt(opts["g"] * H)
    return 10.0 * math.sqrt(max(opts["sigma"], 1e-12) / (opts["rho_liquid"] * opts["radius"]))


def build_bubble(case: BubbleCase, given: dict):
    """The Scene of a bubble case with the caller's options."""
    options = options_for(case)
    opts = resolve_options(case.name, options, given)
    r0, dim = opts["radius"], case.dim
    size = np.asarray(case.size, float)
    dx = opts["dx"] or r0 / case.resolution
    preflight(case.name, opts, np.zeros(dim), size, dx, length=2 * r0, minimum=6,
              tank=None if case.periodic else (np.zeros(dim), size))
    from ..geometry import BoxSurface
    from ..scheme import multiphase_stages
    from ._builder import SceneBuilder
    from ._bubble_diagnostics import bubble_diagnostics
    from ._phases import inside_spheres

    g, H = opts["g"], float(size[-1])
    rho1, rho2 = opts["rho_liquid"], opts["rho_light"]
    sigma = opts["sigma"]
    gravity = [0.0] * (dim - 1) + [-g]
    b = SceneBuilder(case.name, options, given, dim=dim, default_dx=dx, gravity=gravity, description=case.description)
    c1 = liquid_sound_speed(opts, case)
    c2 = opts["c0_light"] or c1 * math.sqrt(rho1 * GAMMA_LIGHT / (rho2 * GAMMA_LIQUID))
    p_b = opts["background"]
    centres = np.asarray(case.centres, float).reshape(-1, dim)
    if opts["datum"] == "bubble" and g > 0:  # the pressure's zero at the bubbles' mean starting height
        p_b = max(p_b, 0.0) - rho1 * g * (H - float(np.mean(centres[:, -1])))
    elif p_b < 0:
        p_b = case.background * rho1 * g * H if g > 0 else sigma / r0
    b.material(rho0=rho1, c0=c1, gamma=GAMMA_LIQUID, nu=opts["mu_liquid"] / rho1, background_pressure=p_b)
    b.material(rho0=rho2, c0=c2, gamma=GAMMA_LIGHT, nu=opts["mu_light"] / rho2, background_pressure=p_b)
    lo, hi = np.zeros(dim), size
    liquid_p = lambda x: rho1 * g * (H - x[:, -1])
    if b.graded > 1.0:  # a uniform patch over the rise path, graded outside it
        half = opts["path_width"] * r0
        p_lo = np.maximum(np.append(centres.min(axis=0)[:-1] - half, centres[:, -1].min() - 1.4 * r0), 0.0)
        p_hi = np.minimum(np.append(centres.max(axis=0)[:-1] + half, opts["path_top"]), size)
        p_lo, p_hi = rise_path_patch(p_lo, p_hi, size, dx)
        b.fluid(p_lo, p_hi, uniform=True, pressure=liquid_p)
        roi = BoxSurface(lo=tuple(p_lo), hi=tuple(p_hi), fill="outside")
        b.fluid(lo, hi, roi=roi, pressure=liquid_p)
    else:
        roi = None
        b.fluid(lo, hi, pressure=liquid_p)

    def light_p(x):  # each particle: the hydrostatic pressure at its bubble's centre + sigma (d - 1)/r0
        near = np.argmin(np.sum((x[:, None, :] - centres[None]) ** 2, axis=-1), axis=1)
        if not opts["quiet_start"]:
            return liquid_p(x)
        return rho1 * g * (H - centres[near, -1]) + sigma * (dim - 1) / r0

    b.phase(inside_spheres(centres, r0), 1, pressure=light_p)
    free_slip = _boundaries(b, case, opts, lo, hi, centres, dx, roi)
    terms = scene_terms(opts)
    inner = (tuple(lo), tuple(hi)) if free_slip and opts["side_push"] == "normal" else ()
    stages = multiphase_stages(terms, walls=not case.periodic, surface_tension=True, free_slip=free_slip,
                               inner=inner, per_phase_walls=opts["wall_phases"] == "per_phase")
    nf, dx_min = b.n_fluid, b.dx

    def diagnostics(frame):
        return bubble_diagnostics(frame, nf, 2, dx_min)

    def validate(path):
        from ..io.hdf5 import read_diagnostics

        return bubble_summary(read_diagnostics(path), case.name)

    u_ref = math.sqrt(g * 2 * r0) if g > 0 else math.sqrt(sigma / (rho1 * r0))
    scene = b.build(t_end=case.t_end, u_ref=u_ref, alpha=opts["alpha"], delta=opts["delta"], surface_tension=sigma,
                    shifting=opts["shifting"], terms=terms, stages=stages, diagnostics=diagnostics, validate=validate)
    if g <= 0:  # a droplet at rest keeps its lattice
        return scene
    from ._scene import DISORDER_SLACK  # a rising bubble disorders the lattice: hysing_tc1's largest count grew
    # from 20 to 28 (K = 25 overflowed at t = 0.32 s: one reallocation, a second compile); K = 30 holds to t = 3

    return dataclasses.replace(scene, neighbor_slack=DISORDER_SLACK)


def scene_terms(opts: dict) -> tuple:
    """The pair terms of ``formulation``: multiphase (Hu & Adams 2006, same-phase delta-SPH and artificial
    viscosity) or single (the single-phase terms across the interface: the stability map's naive form)."""
    from ..scheme import default_multiphase_terms

    from ..physics import ArtificialViscosity, Continuity, DensityDiffusion, LaminarViscosity, ParticleShifting
    from ..physics import PressureGradient

    shift = (ParticleShifting(),) if opts["shifting"] > 0 else ()
    if opts["formulation"] == "multiphase":
        return (*default_multiphase_terms(delta=opts["delta"] > 0, artificial=opts["alpha"] > 0,
                                          viscosity_mean=opts["viscosity_mean"], volumes=opts["volumes"],
                                          viscous_stress=opts["viscous_stress"]), *shift)
    return (Continuity(), *([DensityDiffusion()] if opts["delta"] > 0 else []), PressureGradient(),
            LaminarViscosity(), *([ArtificialViscosity()] if opts["alpha"] > 0 else []), *shift)


#: Hysing et al. (2009) Table XII finest-grid values of test case 1 (TP2D; ``../shared/reference/
#: 01_rising_bubble_hysing/hysing2009_table_values_finest_grid_secondary.csv``)
HYSING_TC1 = {"c_min": 0.9013, "v_max": 0.2417, "y_c3": 1.0813}


def bubble_summary(d: dict, name: str) -> dict:
    """Benchmark quantities of a run's diagnostics: c_min, v_max (with times), y_c at the end (and at t = 3
    with the relative errors against Hysing's test case 1 when ``name`` is hysing_tc1 and the run got there),
    bubble volume drift, largest change of a material's mass."""
    t, v, y = d["time"], d["bubble_rise_velocity"], d["bubble_centroid"][:, -1]
    iv = int(np.nanargmax(v))
    out = {"v_max": float(v[iv]), "t_v_max": float(t[iv]), "y_c_end": float(y[-1]), "t_end": float(t[-1]),
           "volume_drift": float(d["bubble_volume"][-1] / d["bubble_volume"][0] - 1.0),
           "mass_change": float(np.max(np.abs(d["material_mass"][-1] - d["material_mass"][0])))}
    if "bubble_circularity" in d and np.isfinite(d["bubble_circularity"]).any():
        ic = int(np.nanargmin(d["bubble_circularity"]))
        out.update(c_min=float(d["bubble_circularity"][ic]), t_c_min=float(t[ic]))
    if name == "hysing_tc1" and t[-1] >= 3.0 - 1e-6:
        out["y_c3"] = float(np.interp(3.0, t, y))
        for k, ref in HYSING_TC1.items():
            out[f"{k}_error"] = (out[k] - ref) / ref
    return out
