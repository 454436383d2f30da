"""SceneBuilder: the public way to build a scene from geometry (every built-in scene uses it).

    b = SceneBuilder("my_scene", OPTIONS, options, dim=2, default_dx=0.01, gravity=(0.0, -9.81))
    water = b.material(rho0=1000.0, c0=30.0)
    b.tank((0, 0), (1.0, 0.6), open_top=False)
    b.obstacle((0.6, 0.0), (0.7, 0.1))
    b.fluid((0, 0), (0.25, 0.5), density="hydrostatic")
    return b.build(t_end=1.0, alpha=0.02, u_ref=3.0)

Options are resolved once (``COMMON_OPTIONS`` plus the scene's own ``OPTIONS``, the same ``Option``
machinery as ``jsph run --set``); ``b.options`` is the resolved dict and ``b.dx`` the particle
spacing (``--dx``, else ``default_dx``; a scene may round it before adding geometry). Particles are
made as pieces are added, so ``b.n_fluid`` / ``b.n_wall`` are known at once; the scene's rows are
[fluid regions in the order added | tank walls | obstacles in the order added]. Fluid whose cell
overlaps an obstacle is removed. With ``graded`` = R > 1 every fluid region is a particle
diffusion model (Shi et al. 2017) graded from dx at its region of interest to R dx; the reached
ratio is recorded as ``options["graded_reached"]`` and a shortfall is warned about.
"""

from __future__ import annotations

import math
import warnings

import numpy as np

from ..checks import parse_points
from ..geometry import BoxSurface, GradedReachWarning, GradedSet, graded_reach
from ..params import Params
from ..space import Box
from ._common import assemble, finish_scene, fluid_fill, kernel_and_ratio, resolve_options
from ._parts import (FluidPart, Material, WallPart, check_corners, coarse_wall_spacing, fit_tank_walls, graded_walls,
                     initial_density, lid_particles, obstacle_particles, overlaps_box)
from ._scene import COMMON_OPTIONS, Scene, stable_dt
from ._bodies import BodyMixin
from ._phases import PhaseMixin
from ._walls import wall_layers_needed
from ..state import BODY


class SceneBuilder(BodyMixin, PhaseMixin):
    """Collects materials, fluid regions, a tank and obstacles, then ``build()`` returns the Scene.

    name         scene name (HDF5 file DIR/NAME.h5, ``scene`` attribute).
    options      the scene's own documented options {name: Option} (COMMON_OPTIONS are added).
    given        the options the caller passed (``scene(**given)``); unknown names raise ValueError.
    dim          2 or 3.
    default_dx   spacing when the caller gives no dx (or ``dx`` = 0).
    gravity      body acceleration [dim] (None: none); its last component drives ``density="hydrostatic"``.
    description  one line for ``jsph scenes``.
    """

    def __init__(self, name: str, options=None, given=None, *, dim: int, default_dx: float | None = None,
                 gravity=None, description: str = ""):
        if dim not in (2, 3):
            raise ValueError(f"dim: must be 2 or 3, got {dim!r}")
        self.name, self.dim, self.description = str(name), dim, description
        self.option_spec = {**COMMON_OPTIONS, **(options or {})}
        self.options = resolve_options(self.name, options or {}, dict(given or {}))
        self._dx = self.options["dx"] or default_dx
        self.kernel, self.h_ratio = kernel_and_ratio(self.options)
        self.layers = wall_layers_needed(self.kernel.support, self.h_ratio)
        if gravity is not None:
            gravity = [float(g) for g in np.ravel(gravity)]
            if len(gravity) != dim or not all(math.isfinite(g) for g in gravity):
                raise ValueError(f"gravity: expected {dim} finite components, got {gravity!r}")
        self.gravity = gravity
        parse_points(self.options["probes"], dim)  # probes of this scene's dimension (one-line error)
        self.materials: list[Material] = []
        self.fluids: list[FluidPart] = []
        self.walls: list[WallPart] = []
        self.obstacles: list[tuple[np.ndarray, np.ndarray]] = []
        self.bodies: list = []  # _bodies.BodyPart, rows after the walls
        self.tank_box = None
        self.reaches = []
        self._domain = None

    # ------------------------------------------------------------------ geometry
    @property
    def dx(self) -> float:
        """Particle spacing (dx_min of graded models): ``options["dx"]``, else ``default_dx``; settable."""
        if not self._dx:
            raise ValueError(f"dx: scene {self.name!r} sets no default spacing; pass dx > 0 (or set builder.dx)")
        return float(self._dx)

    @dx.setter
    def dx(self, value: float):
        v = float(value)
        if not (math.isfinite(v) and v > 0):
            raise ValueError(f"dx: {value!r} is out of range; valid: dx > 0")
        if self.fluids or self.walls:
            raise ValueError("dx: set the spacing before adding fluid, tank or obstacles")
        self._dx = v

    @property
    def graded(self) -> float:
        return float(self.options["graded"])

    @property
    def law(self) -> dict:
        """The graded layer law: dx_min, ratio, growth (for graded_spacing / graded_fill)."""
        return {"dx_min": self.dx, "ratio": self.graded, "growth": float(self.options["growth"])}

    @property
    def n_fluid(self) -> int:
        return int(sum(len(f.position) for f in self.fluids))

    @property
    def n_wall(self) -> int:
        return int(sum(len(w.position) for w in self.walls))

    def rows(self, block: str) -> slice:
        """Rows of a block of the final particle order: "fluid", "walls" (all), "tank", "lid", "obstacle<i>"
        (the i-th obstacle added), e.g. ``frame["pressure"][b.rows("obstacle0")]`` in diagnostics."""
        nf = self.n_fluid
        if block == "fluid":
            return slice(0, nf)
        if block == "walls":
            return slice(nf, nf + self.n_wall)
        names = [w.name for w in self.walls]  # tank first, then lid and obstacles in the order added
        if block not in names:
            raise ValueError(f"block: {block!r} is not a block of scene {self.name!r}; valid: fluid, walls, "
                             f"{', '.join(names)}")
        k = names.index(block)
        start = nf + sum(len(w.position) for w in self.walls[:k])
        return slice(start, start + len(self.walls[k].position))

    def material(self, material: Material | None = None, **fields) -> int:
        """Add a material (a :class:`Material` or its fields); returns its index (0 for the first)."""
        if material is None:
            material = Material(**fields)
        elif fields:
            raise ValueError("material: give a Material or its fields, not both")
        if not isinstance(material, Material):
            raise ValueError(f"material: expected a jsph.scenes.Material, got {type(material).__name__}")
        self.materials.append(material)
        return len(self.materials) - 1

    def _material_index(self, material) -> int:
        if not isinstance(material, (int, np.integer)) or not 0 <= material < len(self.materials):
            raise ValueError(f"material: {material!r} is not a material index; valid: 0..{len(self.materials) - 1} "
                             f"(add materials with builder.material(...) first)")
        return int(material)

    def fluid(self, lo, hi, *, material: int = 0, roi=None, density=None, pressure=None, velocity=None,
              mass: str = "initial", surface: float | None = None, uniform: bool = False) -> int:
        """Fill the box [lo, hi] with fluid of ``material``; returns the number of particles added.

        roi       graded models: the region of interest the spacing is dx at (default: every face of
                  the box, ``BoxSurface(faces="all", fill="inside")``: fine at walls and free surface);
                  e.g. ``BoxSurface(faces=("+x", "-y"))``, or ``builder.obstacle_roi()`` around an obstacle.
        density   None: the material's rho0; "hydrostatic": Tait density in hydrostatic balance under
                  ``gravity`` below the free surface ``surface`` (default: the box top, hi[-1]);
                  a number; or a callable position [N, d] -> [N].
        pressure  instead of density: initial pressure callable position -> [N] (without the
                  background pressure), turned into density through the inverse Tait EOS.
        velocity  None (rest), a vector [d], or a callable position [N, d] -> [N, d].
        mass      "initial": m = rho_initial spacing^d (the summation density reproduces the initial
                  density); "reference": m = rho0 spacing^d (sum m = rho0 * volume exactly).
        uniform   a uniform lattice at dx even in a graded model (a fine patch: e.g. the impact zone,
                  beside a graded region that has it as a hole, ``roi=BoxSurface(lo, hi, fill="outside")``).
        """
        mi = self._material_index(material)
        m = self.materials[mi]
        lo, hi = check_corners("fluid", lo, hi, self.dim)
        if mass not in ("initial", "reference"):
            raise ValueError(f"mass: must be 'initial' or 'reference', got {mass!r}")
        roi_eff = BoxSurface(faces="all", fill="inside") if roi is None else roi
        fill_opts = {**self.options, "scene": self.name, **({"graded": 1.0} if uniform else {})}
        x, s = fluid_fill(fill_opts, lo, hi, self.dx, roi=roi)
        if self.graded > 1.0 and not uniform:
            where = f"fluid region {np.round(lo, 6).tolist()}-{np.round(hi, 6).tolist()}"
            self.reaches.append(graded_reach(GradedSet(x, s), **self.law, roi=roi_eff, lo=lo, hi=hi,
                                             where=where))
        rho = initial_density(x, m, density, pressure, surface if surface is not None else float(hi[-1]), self.gravity)
        vel = self._velocity(x, velocity)
        rho_mass = rho if mass == "initial" else np.full(len(x), m.rho0)
        part = FluidPart(x, s, rho, rho_mass, vel, mi, lo, hi)
        for olo, ohi in self.obstacles:
            part.keep(~overlaps_box(part.position, part.spacing, olo, ohi))
        for body in self.bodies:  # bodies added before this fluid (``body``, ``solid``: _bodies.BodyMixin)
            part.keep(~body.overlaps(part.position, part.spacing))
        self.fluids.append(part)
        return len(part.position)

    def _velocity(self, x, velocity) -> np.ndarray:
        if velocity is None:
            return np.zeros_like(x)
        v = np.asarray(velocity(x) if callable(velocity) else velocity, np.float64)
        try:
            return np.array(np.broadcast_to(v, x.shape))
        except ValueError:
            raise ValueError(f"velocity: expected [{self.dim}] or [N, {self.dim}], got shape {v.shape}") from None

    def tank(self, lo, hi, *, open_top: bool = True, open_axes=(), fine=None, spacing: float | None = None,
             material: int = 0) -> int:
        """Dummy-wall tank (Adami et al. 2012) around the inner box [lo, hi], ``layers`` deep; returns its size.

        open_top   no lid (the last axis is open upwards); open_axes: axes without walls (periodic).
        fine       graded models (graded > 1): walls graded along their faces by the distance from these
                   regions of interest (``_parts.graded_walls``; 3D: continuing the fluid added before, cell
                   for cell, any ``fine``); None: uniform at dx.
        spacing    uniform walls at this spacing instead of dx: a graded model whose fluid is coarse along
                   every wall (3D; e.g. ``coarse_wall_spacing``): coarse fluid next to fine walls would list
                   (h_ij / dx)^3 times the wall neighbours and set the list width of every particle.
        """
        if self.tank_box is not None:
            raise ValueError("tank: a scene has one tank (add obstacles for walls inside it)")
        mi = self._material_index(material)
        lo, hi = check_corners("tank", lo, hi, self.dim)
        open_axes = tuple(int(a) for a in open_axes)
        if fine is not None and self.graded > 1.0:
            if open_axes:
                raise ValueError("fine: graded tank walls need open_axes=(); use fine=None (uniform walls)")
            g = graded_walls(lo, hi, self.dx, self.layers, fine, self.law, open_top=open_top, fluids=self.fluids)
            x, s = g.position, g.spacing
        else:
            w = self.dx if spacing is None else float(spacing)
            if not (np.isfinite(w) and w >= self.dx * (1 - 1e-9)):
                raise ValueError(f"spacing: tank walls need a finite spacing >= dx = {self.dx:g}, got {spacing}")
            x = fit_tank_walls(lo, hi, w, self.layers, open_top=open_top, open_axes=open_axes)
            s = np.full(len(x), w)
        self.tank_box = (lo, hi, bool(open_top), open_axes)
        # tank walls before obstacles, whatever the order
        nominal = self.dx if spacing is None else float(spacing)  # graded walls: dx (their finest cells)
        self.walls.insert(0, WallPart(x, s, mi, nominal, "tank"))
        return len(x)

    def lid(self, lo, hi, *, material: int = 0) -> int:
        """The lid of the open tank [lo, hi] as wall block "lid" (tank + lid = the closed tank); returns its size."""
        x = lid_particles(self.tank_box, lo, hi, self.dx, self.layers, self.dim)
        self.walls.append(WallPart(x, np.full(len(x), self.dx), self._material_index(material), self.dx, "lid"))
        return len(x)

    def coarse_wall_spacing(self, lo, hi, *, open_top: bool = True) -> float:
        """The largest uniform wall spacing that matches the fluid along every face of the tank [lo, hi]:
        the smallest spacing of the fluid particles within 2 of their spacings of a wall face (dx for a
        uniform model). Call after the fluid is added."""
        return coarse_wall_spacing(self.fluids, lo, hi, self.dx, open_top=open_top)

    def obstacle(self, lo, hi, *, spacing: float | None = None, graded: bool = False, material: int = 0) -> int:
        """A solid rectangular obstacle [lo, hi] of wall particles; fluid is removed where it overlaps.

        spacing  particle spacing (default min(dx, smallest edge / 2), at least two particles across).
        graded   graded models: fine (``spacing``) at the obstacle's faces, coarser inside.
        Returns the number of wall particles.
        """
        mi = self._material_index(material)
        lo, hi = check_corners("obstacle", lo, hi, self.dim)
        s = min(self.dx, float(np.min(hi - lo)) / 2) if spacing is None else float(spacing)
        if not (math.isfinite(s) and 0 < s <= float(np.min(hi - lo))):
            raise ValueError(f"spacing: {spacing!r} is out of range; valid: 0 < spacing <= the obstacle's "
                             f"smallest edge {float(np.min(hi - lo)):.4g}")
        g = obstacle_particles(lo, hi, s, self.law if graded else None)
        # the time step follows the finest obstacle particle (a graded fill may shrink a short side's cells)
        self.walls.append(WallPart(g.position, g.spacing, mi, min(s, float(g.spacing.min())),
                                   f"obstacle{len(self.obstacles)}"))
        self.obstacles.append((lo, hi))
        for f in self.fluids:
            f.keep(~overlaps_box(f.position, f.spacing, lo, hi))
        return len(g.position)

    def obstacle_roi(self, i: int = -1) -> BoxSurface:
        """Region of interest "around obstacle i" (its box, fine outside it): for ``fluid(roi=...)``
        (the fluid then has an exact hole there) or ``tank(fine=[...])``."""
        if not self.obstacles:
            raise ValueError("obstacle_roi: add an obstacle first")
        lo, hi = self.obstacles[i]
        return BoxSurface(lo=tuple(lo), hi=tuple(hi), fill="outside")

    def domain(self, lo, hi, periodic=None) -> Box:
        """Set the simulation box (periodic axes, the neighbour-search grid); default: see ``build``."""
        self._domain = Box(lo, hi, periodic)
        return self._domain

    # ------------------------------------------------------------------ build
    def stable_dt(self, *, u_ref: float = 0.0, cfl: float | None = None) -> float:
        """Fixed time step from the CFL, viscous and body-force limits (``stable_dt``) at the finest
        nominal spacing (dx or an obstacle's), the largest c0 and nu of the materials and |gravity|;
        ``cfl`` defaults to the option ``cfl`` (0.25), the one the adaptive step uses."""
        self._need_materials()
        cfl = float(self.options.get("cfl", 0.25)) if cfl is None else float(cfl)
        h_min = self.h_ratio * min([self.dx] + [w.dx_nominal for w in self.walls])
        g = math.hypot(*self.gravity) if self.gravity is not None else 0.0
        return stable_dt(h_min=h_min, c0=max(m.c0 for m in self.materials), u_ref=u_ref,
                         nu=max(m.nu for m in self.materials), g=g, cfl=cfl)

    def _need_materials(self):
        if not self.materials:
            raise ValueError(f"material: scene {self.name!r} defines none; call builder.material(rho0=..., c0=...)")

    def default_domain(self, x: np.ndarray, spacing: np.ndarray) -> Box:
        """Bounding box of the particles, padded by 10 % of its size plus a kernel support; with an
        open-top tank the top is raised by the tank's height (room for splashes)."""
        lo, hi = x.min(axis=0), x.max(axis=0)
        pad = 0.1 * (hi - lo) + 2 * self.kernel.support * self.h_ratio * float(spacing.max())
        lo, hi = lo - pad, hi + pad
        if self.tank_box is not None and self.tank_box[2]:
            hi[-1] += self.tank_box[1][-1] - self.tank_box[0][-1]
        return Box(lo, hi)

    def _box_for(self, x: np.ndarray, spacing: np.ndarray) -> Box:
        if self._domain is None:
            return self.default_domain(x, spacing)
        lo, hi = np.asarray(self._domain.lo), np.asarray(self._domain.hi)
        tol = 1e-9 * float(np.max(hi - lo))
        out = np.any((x < lo - tol) | (x > hi + tol), axis=1)
        if out.any():
            raise ValueError(f"domain: {int(out.sum())} particle(s) outside the box {lo.tolist()}-{hi.tolist()}, "
                             f"e.g. at {x[out][0].tolist()}; enlarge it (or leave domain() out for the default)")
        return self._domain

    def graded_reached(self) -> float:
        """max fluid spacing / dx (1 for uniform models), warning when below the request (the fluid is
        the graded model: walls follow it, ``tank(fine=...)``)."""
        if self.graded == 1.0:
            return 1.0
        s = np.concatenate([f.spacing for f in self.fluids])
        reached = float(s.max() / self.dx)
        if self.reaches:
            worst = max(self.reaches, key=lambda r: r.available)._replace(reached=reached)
            if worst.short:
                warnings.warn(worst.message() + f" (scene {self.name!r})", GradedReachWarning, stacklevel=3)
        return round(reached, 4)

    def build(self, *, t_end: float, dt: float | None = None, u_ref: float = 0.0, cfl: float | None = None,
              alpha: float = 0.0, beta: float = 0.0, delta: float = 0.0, shifting: float = 0.0,
              surface_tension: float = 0.0, terms=None, stages=None, wall_bc: str = "no_slip", motions=(),
              diagnostics=None, validate=None, analytic_loss=None) -> Scene:
        """The Scene: particles [fluid | walls], scheme, neighbour search, params, dt.

        t_end        default end time (``options["t_end"]`` overrides it when > 0).
        dt           fixed reference step (default :meth:`stable_dt` with ``u_ref``, ``cfl``).
        alpha, beta  artificial viscosity; delta: delta-SPH coefficient; shifting: particle-shifting
                     coefficient; surface_tension: sigma (Params leaves, differentiable).
        terms        the scene's physics terms in any order (``jsph.physics``: Continuity, DensityDiffusion,
                     PressureGradient, ArtificialViscosity, LaminarViscosity, EnergyEquation, ParticleShifting;
                     default continuity + pressure + artificial viscosity), arranged by ``wcsph_stages``.
        stages       the scheme's stages instead of ``wcsph_stages(terms)`` (multiphase scenes:
                     ``jsph.scheme.multiphase_stages(terms, ...)``).
        wall_bc      "no_slip" | "free_slip": the velocity walls show to the viscous terms.
        motions      prescribed motions of wall blocks (``jsph.integrator.PrescribedMotion("obstacle0", ...)``,
                     ``SlidingWall("tank", ...)``); blocks are named "tank", "obstacle0", "obstacle1", ...
        diagnostics(frame) -> dict, validate(h5 path) -> dict, analytic_loss(out, p0) -> scalar: see Scene.
        """
        self._need_materials()
        if self.n_fluid == 0:
            raise ValueError(f"fluid: scene {self.name!r} has no fluid particles (add builder.fluid(lo, hi))")
        self._check_inside_tank()
        fx = np.concatenate([f.position for f in self.fluids])
        solids = self.walls + self.bodies  # rows [walls | bodies]
        wx = np.concatenate([w.position for w in solids]) if solids else np.zeros((0, self.dim))
        ws = np.concatenate([w.spacing for w in solids]) if solids else np.zeros(0)
        fs = np.concatenate([f.spacing for f in self.fluids])
        mats = self.materials
        material = np.concatenate([np.full(len(f.position), f.material) for f in self.fluids]
                                  + [np.full(len(w.position), w.material) for w in solids]).astype(np.int32)
        rho_wall = np.concatenate([np.full(len(w.position), mats[w.material].rho0) for w in solids]
                                  + [np.zeros(0)])
        box = self._box_for(np.concatenate([fx, wx]), np.concatenate([fs, ws]))
        p, scheme, search, dtype = assemble(
            fluid_x=fx, fluid_dx=fs, wall_x=wx, wall_dx=ws, rho_fluid=np.concatenate([f.density for f in self.fluids]),
            rho_wall=rho_wall, box=box, opts=self.options, kernel=self.kernel, h_ratio=self.h_ratio,
            velocity=np.concatenate([f.velocity for f in self.fluids]), wall_bc=wall_bc,
            wall_blocks=[(w.name, len(w.position)) for w in self.walls]
            + [(b.name, len(b.position), BODY) for b in self.bodies],
            material=material, rho_mass=np.concatenate([f.rho_mass for f in self.fluids]), terms=terms, stages=stages)
        dt = self.stable_dt(u_ref=u_ref, cfl=cfl) if dt is None else float(dt)
        rigid = None
        if self.bodies:
            from ._bodies import rigid_bodies

            rigid = rigid_bodies(self.bodies, dtype)
            motions = tuple(motions) + (rigid,)
        params = Params.create(dim=self.dim, h_ratio=self.h_ratio, alpha=alpha, beta=beta,
                               c0=[m.c0 for m in mats], rho0=[m.rho0 for m in mats], gamma=[m.gamma for m in mats],
                               viscosity=[m.rho0 * m.nu for m in mats],
                               background_pressure=[m.background_pressure for m in mats], gravity=self.gravity,
                               delta=delta, surface_tension=surface_tension, shifting=shifting,
                               bodies=None if rigid is None else rigid.initial, dtype=dtype)
        t_end = self.options["t_end"] or float(t_end)
        options = {**self.options, "dx": self.dx, "t_end": t_end, "graded_reached": self.graded_reached()}
        return finish_scene(self.name, options, p, params, scheme, dt, t_end, search, diagnostics=diagnostics,
                            validate=validate, description=self.description, analytic_loss=analytic_loss,
                            option_spec=self.option_spec, motions=tuple(motions))

    def _check_inside_tank(self):
        if self.tank_box is None:
            return
        lo, hi, open_top, open_axes = self.tank_box
        tol = 1e-9 * float(np.max(hi - lo))
        top = hi.copy()
        if open_top:
            top[-1] = np.inf  # fluid may stand above the walls of an open tank
        for name, items in (("fluid", [(f.lo, f.hi) for f in self.fluids]), ("obstacle", self.obstacles)):
            for a_lo, a_hi in items:
                if np.any(a_lo < lo - tol) or np.any(a_hi > top + tol):
                    raise ValueError(f"{name}: box {a_lo.tolist()}-{a_hi.tolist()} is not inside the tank "
                                     f"{lo.tolist()}-{hi.tolist()}")
