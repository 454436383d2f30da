"""Shared scene assembly: resolve the common options, build the scheme, search and dt."""

from __future__ import annotations

import numpy as np

from ..kernels import KERNELS
from ..layout import Layout
from ..scheme import DEFAULT_TERMS, Scheme, wcsph_stages
from ..space import Box
from ..state import FLUID, WALL, Particles
from ._options import check_resolution, resolve_options  # noqa: F401  (re-exported)
from ._scene import Scene, auto_nnps, make_search_for


def kernel_and_ratio(opts: dict):
    kernel = KERNELS[opts["kernel"]]()
    h_ratio = opts["h_ratio"] or kernel.default_h_ratio
    return kernel, float(h_ratio)


def dtype_of(opts: dict):
    """jnp.float32 or jnp.float64; float64 needs JAX's 64-bit mode, which a scene never switches on by
    itself (a global flag: the application enables it, e.g. ``jsph run --dtype float64``)."""
    import jax
    import jax.numpy as jnp

    if opts["dtype"] == "float64":
        if not jax.config.jax_enable_x64:
            raise ValueError("dtype: float64 needs JAX's 64-bit mode; call jax.config.update('jax_enable_x64', "
                             "True) (or set JAX_ENABLE_X64=1) before building the scene")
        return jnp.float64
    return jnp.float32


def assemble(*, fluid_x, fluid_dx, wall_x, wall_dx, rho_fluid, rho_wall, box: Box, opts: dict, kernel,
             h_ratio: float, velocity=None, material=None, rho_mass=None, terms=None, wall_bc="no_slip",
             wall_blocks=None, stages=None):
    """Particles ordered [fluid | walls], the scheme and the neighbour search for them.

    Masses are rho_mass * spacing^d (Shi et al. 2017: proportional to the particle's own area or
    volume); rho_mass defaults to the initial fluid density ``rho_fluid`` (e.g. hydrostatic) and is
    the wall density ``rho_wall`` for walls. ``material`` [N] (optional): each particle's index into
    the per-material parameters (default 0). ``terms`` (optional): the scene's physics terms, passed
    to the scheme unchanged. ``stages`` (optional): the scheme's stages instead of ``wcsph_stages(terms)``
    (e.g. ``scheme.multiphase_stages``)."""

    dtype = dtype_of(opts)
    nf, nw = len(fluid_x), len(wall_x)
    dim = box.dim
    x = np.concatenate([fluid_x, wall_x.reshape(-1, dim)], axis=0)
    spacing = np.concatenate([np.broadcast_to(fluid_dx, (nf,)), np.broadcast_to(wall_dx, (nw,))])
    rho = np.concatenate([np.broadcast_to(rho_fluid, (nf,)), np.broadcast_to(rho_wall, (nw,))])
    if wall_blocks is not None:  # (name, count) wall blocks, or (name, count, kind) for rigid-body blocks
        wall_blocks = [(w[0], w[2] if len(w) > 2 else WALL, w[1]) for w in wall_blocks]  # (name, kind, count)
        if sum(w[2] for w in wall_blocks) != nw:
            raise ValueError(f"wall_blocks: counts add up to {sum(w[2] for w in wall_blocks)}, the walls have "
                             f"{nw} rows")
    layout = (Layout.from_counts(nf, nw) if wall_blocks is None
              else Layout.from_blocks([("fluid", FLUID, nf)] + list(wall_blocks)))
    kind = layout.kinds()  # the particle kinds are the layout's, by construction
    vel = np.zeros_like(x)
    if velocity is not None:
        vel[:nf] = velocity
    rho_m = rho_fluid if rho_mass is None else rho_mass
    rho0 = np.concatenate([np.broadcast_to(rho_m, (nf,)), np.broadcast_to(rho_wall, (nw,))])
    # mass proportional to the particle's own area/volume (Shi et al. 2017) at the reference density
    mass = rho0 * spacing**dim
    p = Particles.create(x, spacing=spacing, density=rho, mass=mass, velocity=vel, h_ratio=h_ratio, kind=kind,
                         material=material, dtype=dtype)
    terms = DEFAULT_TERMS if terms is None else tuple(terms)
    if stages is None:
        stages = wcsph_stages(terms, walls=layout.n - nf > 0, bodies=layout.n_body > 0)
    scheme = Scheme(box=box, layout=layout, stages=tuple(stages),
                    kernel=kernel, h_mode=opts["h_mode"], h_average=opts["h_average"], wall_bc=wall_bc)
    if opts["nnps"] == "auto":  # resolved here, where the particles are known (and recorded in the options)
        opts["nnps"] = auto_nnps(spacing, float(opts.get("graded", 1.0)))
    search = make_search_for(opts["nnps"], box, kappa=kernel.support, h_min=float(h_ratio * spacing.min()),
                             skin_fraction=opts["skin"], pair_h=scheme.pair_h)
    return p, scheme, search, dtype


def finish_scene(name: str, options: dict, particles, params, scheme, dt: float, t_end: float, search, *,
                 diagnostics=None, validate=None, description: str = "", **fields) -> Scene:
    """The one place a ``Scene`` is constructed (every scene, built-in or user-written, goes through
    :class:`jsph.scenes.SceneBuilder.build`, which calls this); ``fields``: further Scene fields
    (e.g. ``analytic_loss``, ``option_spec``)."""
    extra = {} if diagnostics is None else {"diagnostics": diagnostics}
    if validate is not None:
        extra["validate"] = validate
    return Scene(name, options, particles, params, scheme, dt, t_end, search, description=description, **extra,
                 **fields)


class LatticeRemainderWarning(UserWarning):
    """A uniform fluid box whose edge is no whole number of dx: the lattice leaves the remainder empty."""


def _warn_short_lattice(opts: dict, lo, hi, dx: float):
    """Warn when the uniform lattice stops short of ``hi`` (e.g. a free surface below the asked depth: a
    water entry then hits the water late; graded fills keep their fine region's faces)."""
    import warnings

    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    ext = hi - lo
    n = np.floor(ext / dx * (1 + 1e-6))
    short = ext - n * dx
    if np.any(short > 1e-6 * ext):
        a = int(np.argmax(short))
        warnings.warn(LatticeRemainderWarning(
            f"dx: {ext[a]:g} / {dx:g} = {ext[a] / dx:.3f} is no whole number of rows on axis {a}: the uniform fluid "
            f"ends at {lo[a] + n[a] * dx:.6g} instead of {hi[a]:g} ({short[a]:.3g} short; scene "
            f"{opts.get('scene', '?')!r}); for the full extent use dx = {ext[a]:g} / k, "
            f"e.g. {ext[a] / max(n[a], 1):.6g}"),
            stacklevel=3)


def fluid_fill(opts: dict, lo, hi, dx: float, roi=None):
    """Fluid particles in the box [lo, hi]: a uniform lattice (graded = 1) or the particle diffusion
    model of Shi et al. (2017) graded from dx at ``roi`` (default: every face of the box, so that
    walls and free surfaces are fine and the core coarse) to graded * dx.
    Returns (position [N, d], spacing [N])."""
    from ..geometry import BoxSurface, graded_fill, lattice

    from ..memory import check_scene_size

    check_scene_size(opts, lo, hi, dx, name=opts.get("scene", "scene"))  # refuse before any allocation
    ratio = opts["graded"]
    if ratio == 1.0:
        x = lattice(lo, hi, dx)
        _warn_short_lattice(opts, lo, hi, dx)
        return x, np.full(len(x), dx)
    roi = BoxSurface(faces="all", fill="inside") if roi is None else roi
    g = graded_fill(lo, hi, dx_min=dx, ratio=ratio, roi=roi, growth=opts["growth"])
    return g.position, g.spacing
