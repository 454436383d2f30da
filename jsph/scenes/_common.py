"""Shared scene assembly: resolve the common options, build the scheme, search and dt."""

from __future__ import annotations

import numpy as np

from ..kernels import KERNELS
from ..neighbors import METHODS
from ..scheme import WCSPH
from ..space import Box
from ..state import FLUID, WALL, Particles
from ._scene import COMMON_OPTIONS, Option, make_search_for


def resolve_options(name: str, own: dict[str, Option], given: dict) -> dict:
    """Merge defaults with ``given``; unknown keys and ill-typed values raise ValueError."""
    spec = {**COMMON_OPTIONS, **own}
    unknown = sorted(set(given) - set(spec))
    if unknown:
        raise ValueError(f"scene {name!r}: unknown option(s) {', '.join(unknown)}; valid: {', '.join(sorted(spec))}")
    out = {k: o.default for k, o in spec.items()}
    for k, v in given.items():
        out[k] = spec[k].parse(k, v)
    if out["nnps"] not in METHODS:
        raise ValueError(f"nnps: unknown method {out['nnps']!r}; valid: {', '.join(sorted(METHODS))}")
    return out


def kernel_and_ratio(opts: dict):
    kernel = KERNELS[opts["kernel"]]()
    h_ratio = opts["h_ratio"] or kernel.default_h_ratio
    return kernel, float(h_ratio)


def dtype_of(opts: dict):
    import jax
    import jax.numpy as jnp

    if opts["dtype"] == "float64":
        jax.config.update("jax_enable_x64", True)
        return jnp.float64
    return jnp.float32


def assemble(*, fluid_x, fluid_dx, wall_x, wall_dx, rho_fluid, rho_wall, box: Box, opts: dict, kernel,
             h_ratio: float, velocity=None, scheme_kwargs=None, material=None, rho_mass=None):
    """Particles ordered [fluid | walls], the scheme and the neighbour search for them.

    Masses are rho_mass * spacing^d (Shi et al. 2017: proportional to the particle's own area or
    volume); rho_mass defaults to the initial fluid density ``rho_fluid`` (e.g. hydrostatic)."""
    import jax.numpy as jnp

    dtype = dtype_of(opts)
    nf, nw = len(fluid_x), len(wall_x)
    dim = box.dim
    x = np.concatenate([fluid_x, wall_x.reshape(-1, dim)], axis=0)
    spacing = np.concatenate([np.broadcast_to(fluid_dx, (nf,)), np.broadcast_to(wall_dx, (nw,))])
    rho = np.concatenate([np.broadcast_to(rho_fluid, (nf,)), np.broadcast_to(rho_wall, (nw,))])
    kind = np.concatenate([np.full(nf, FLUID), np.full(nw, WALL)]).astype(np.int32)
    vel = np.zeros_like(x)
    if velocity is not None:
        vel[:nf] = velocity
    rho_m = rho_fluid if rho_mass is None else rho_mass
    rho0 = np.concatenate([np.broadcast_to(rho_m, (nf,)), np.broadcast_to(rho_wall, (nw,))])
    # mass proportional to the particle's own area/volume (Shi et al. 2017) at the reference density
    mass = rho0 * spacing**dim if material is None else None
    p = Particles.create(x, spacing=spacing, density=rho, mass=mass, velocity=vel, h_ratio=h_ratio, kind=kind,
                         material=material, dtype=dtype)
    scheme = WCSPH(box=box, n_fluid=nf, n_wall=nw, kernel=kernel, h_mode=opts["h_mode"],
                   h_average=opts["h_average"], **(scheme_kwargs or {}))
    search = make_search_for(opts["nnps"], box, kappa=kernel.support, h_min=float(h_ratio * spacing.min()),
                             skin_fraction=opts["skin"], pair_h=scheme.pair_h)
    return p, scheme, search, dtype


def fluid_rows(frame: dict, n_fluid: int) -> dict:
    return {k: (v[:n_fluid] if hasattr(v, "shape") and v.ndim >= 1 and v.shape[0] > n_fluid else v)
            for k, v in frame.items()}


def check_resolution(name: str, dx: float, length: float, minimum: int):
    if length / dx < minimum:
        raise ValueError(f"dx: {dx} is too coarse for scene {name!r}: need dx <= {length / minimum:.4g} "
                         f"(at least {minimum} particles across {length:g})")


def fluid_fill(opts: dict, lo, hi, dx: float, roi=None):
    """Fluid particles in the box [lo, hi]: a uniform lattice (graded = 1) or the particle diffusion
    model of Shi et al. (2017) graded from dx at ``roi`` (default: every face of the box, so that
    walls and free surfaces are fine and the core coarse) to graded * dx.
    Returns (position [N, d], spacing [N])."""
    from ..geometry import BoxSurface, graded_fill, lattice

    ratio = opts["graded"]
    if ratio == 1.0:
        x = lattice(lo, hi, dx)
        return x, np.full(len(x), dx)
    roi = BoxSurface(faces="all", fill="inside") if roi is None else roi
    g = graded_fill(lo, hi, dx_min=dx, ratio=ratio, roi=roi, growth=opts["growth"])
    return g.position, g.spacing
