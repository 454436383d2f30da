"""Memory and size check BEFORE any geometry or JAX work: estimate, compare, refuse clearly.

    estimate_particles(dim, extents, dx, graded=1, growth=1.1, wall_layers=3) -> int
    neighbor_capacity(dim, kappa=2, h_ratio=1.23) -> K (neighbour-list width)
    run_bytes(n, dim, K, itemsize=4) -> dict of the largest arrays of a forward run [bytes]
    grad_bytes(n, dim, K, n_steps, checkpoint_every=None, itemsize=4, remat_step=False) -> dict (+ residuals)
    check_memory(estimate: dict, what: str) -> raises MemoryLimitError if sum > available_bytes()
    check_scene_size(opts, lo, hi, dx, dim, name=) -> the estimate (called where a scene resolves dx)
    check_rollout_memory(scene, n_steps, checkpoint_every=, grad=, batch=, remat_step=) -> refuse a gradient / batch
    check_list_memory(scene, nbrs, what) -> refuse a run once the list is allocated (its real width K)

Estimates (deliberately on the generous side of the measured peak RSS, ``experiments/memory_peak.py``):
* particles: the fluid box volume / dx^d for a uniform model; for a graded model of ratio R and
  growth g the fine band (layers k = 0..log_g R of spacing dx g^k over the box surface) plus the
  core at R dx; walls: a shell of ``wall_layers`` spacings around the tank (``tank_extents``, by
  default the fluid box).
* neighbour capacity K: 2.5 x the kernel's neighbour count (pi (kappa h/dx)^2 in 2D, 4/3 pi (..)^3
  in 3D), rounded up to 8 -- the list's slack, the reallocation growth (x 1.25) and graded h.
* forward run: per particle ~ 3 copies (chunk start, carry, new) of the state (4 d + 10 values);
  per slot of the [N, K] list the index (int32) and ``PAIR_VALUES[d]`` live pair values (r, x_ij,
  v_ij, W, grad W, h_ij, ... and XLA's fusion temporaries), calibrated on the measured peak RSS
  of dam breaks (2D, 0.05-3.7 M particles: 3.47 kB per particle at K = 48 -> 17.0 values; 3D, 0.16-0.6 M:
  8.8 kB at K = 160 -> 12.7 values; rounded up); host geometry (float64 lattice and its mesh grid);
  the runtime itself (JAX, compiled code: ``RUNTIME_BYTES``).
* gradient: the forward per step is kept for the backward pass (residuals: the pair quantities of
  every step of a checkpoint segment plus one state per segment boundary).
The available memory is ``MemAvailable`` of /proc/meminfo, or ``JSPH_MAX_MEMORY`` (bytes, or with
a unit: 500M, 8G, 1.5T) when set (``jsph run/calibrate --max-memory`` sets it): that is the way to
proceed when the estimate is known to be pessimistic for a case.
"""

from __future__ import annotations

import contextlib
import math
import os

import numpy as np

from .checks import ValidationError

ENV = "JSPH_MAX_MEMORY"
#: live values per neighbour-list slot in a forward step, by dimension (measured; see module doc)
PAIR_VALUES = {1: 12, 2: 18, 3: 14}
#: the process before any particle array: Python, JAX, XLA's compiled step (measured peak RSS of a
#: 2.5k-particle run: about 0.6 GiB)
RUNTIME_BYTES = 600 * 2**20
_UNITS = {"": 1, "B": 1, "K": 2**10, "M": 2**20, "G": 2**30, "T": 2**40}


class MemoryLimitError(ValidationError):
    """The estimated memory of a run exceeds the available memory (one-line message)."""


def parse_bytes(text, name: str = ENV) -> int:
    """'123', '500M', '8G', '1.5T' (binary units, optional trailing 'B' / 'iB') -> bytes."""
    s = str(text).strip().upper().removesuffix("IB").removesuffix("B")
    unit = s[-1:] if s[-1:] in _UNITS and s[-1:] != "" and not s[-1:].isdigit() else ""
    try:
        value = float(s[: len(s) - len(unit)]) * _UNITS[unit]
    except ValueError:
        raise ValidationError(f"{name}: cannot read {text!r}; valid: bytes or a number with K, M, G, T "
                              "(e.g. 8G)") from None
    if not (math.isfinite(value) and value > 0):
        raise ValidationError(f"{name}: {text!r} is out of range; valid: > 0 (e.g. 8G)")
    return int(value)


def available_bytes() -> tuple[int, str]:
    """(bytes, source): JSPH_MAX_MEMORY if set, else MemAvailable of /proc/meminfo."""
    if os.environ.get(ENV):
        return parse_bytes(os.environ[ENV]), f"{ENV}={os.environ[ENV]}"
    try:
        with open("/proc/meminfo") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024, "MemAvailable"
    except OSError:
        pass
    try:
        return os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE"), "free physical memory"
    except (ValueError, OSError, AttributeError):
        return 2**62, "unknown (no check)"


@contextlib.contextmanager
def max_memory(limit):
    """Context manager: ``with jsph.memory.max_memory("64G"): make_scene(...)`` (sets JSPH_MAX_MEMORY)."""
    old = os.environ.get(ENV)
    os.environ[ENV] = str(limit)
    parse_bytes(os.environ[ENV])
    try:
        yield
    finally:
        if old is None:
            os.environ.pop(ENV, None)
        else:
            os.environ[ENV] = old


def human(n: float) -> str:
    for unit, size in (("TiB", 2**40), ("GiB", 2**30), ("MiB", 2**20), ("KiB", 2**10)):
        if n >= size:
            return f"{n / size:.3g} {unit}"
    return f"{int(n)} B"


def estimate_particles(dim: int, extents, dx: float, graded: float = 1.0, growth: float = 1.1,
                       wall_layers: int = 3, tank_extents=None) -> int:
    """Particles of a box of edge lengths ``extents`` (fluid) filled at spacing dx, plus the wall shell
    around ``tank_extents`` (default: the fluid box) (see module doc)."""
    ext = np.asarray(extents, np.float64).reshape(-1)
    if ext.size == 1:
        ext = np.full(dim, ext[0])
    tank = ext if tank_extents is None else np.maximum(np.asarray(tank_extents, np.float64).reshape(-1), ext)
    dx = float(dx)
    volume = float(np.prod(ext))
    if graded <= 1.0:
        fluid = volume / dx**dim
    else:
        area = float(sum(np.prod(np.delete(ext, a)) for a in range(dim))) * 2.0
        n_layers = math.ceil(math.log(graded) / math.log(growth)) if growth > 1 else 0
        band = sum(area / (dx * growth**k) ** (dim - 1) for k in range(n_layers + 1))
        fluid = band + volume / (graded * dx) ** dim
    shell = float(np.prod(tank + 2 * wall_layers * dx)) - float(np.prod(tank))
    return int(fluid + shell / dx**dim)


def neighbor_capacity(dim: int, kappa: float = 2.0, h_ratio: float = 1.23) -> int:
    """K: 2.5 x the kernel's neighbour count at uniform spacing, rounded up to a multiple of 8."""
    r = kappa * h_ratio
    count = math.pi * r * r if dim == 2 else (4.0 / 3.0 * math.pi * r**3 if dim == 3 else 2 * r)
    return 8 * math.ceil(2.5 * count / 8)


def run_bytes(n: int, dim: int, K: int, itemsize: int = 4) -> dict:
    """The largest arrays of a forward run of n particles (bytes, by what they hold)."""
    return {"particle state (x3 copies)": 3 * n * (4 * dim + 10) * itemsize,
            "neighbour list and pair quantities": n * K * (4 + PAIR_VALUES[dim] * itemsize),
            "host geometry (float64 lattice)": 4 * n * dim * 8, "runtime (JAX, compiled code)": RUNTIME_BYTES}


def grad_bytes(n: int, dim: int, K: int, n_steps: int, checkpoint_every=None, itemsize: int = 4,
               remat_step: bool = False) -> dict:
    """A gradient through n_steps: the forward plus the checkpointed residuals (per step of a
    segment the pair quantities, per segment boundary one state; ``remat_step``: one step's pair
    quantities and one state per step of a segment). ``checkpoint_every``: resolved segment lengths
    (an int, a tuple, or None / () for none: ``run.core.resolve_schedule`` resolves "auto")."""
    ks = checkpoint_every if isinstance(checkpoint_every, (tuple, list)) else (checkpoint_every or n_steps,)
    ks = tuple(ks) or (n_steps,)
    seg = max(1, int(min(ks)))
    n_seg = math.ceil(n_steps / seg) + sum(int(k) for k in ks[1:]) + (seg if remat_step else 0)
    out = run_bytes(n, dim, K, itemsize)
    out["checkpointed residuals"] = ((1 if remat_step else seg) * n * K * PAIR_VALUES[dim] * itemsize
                                     + n_seg * n * (4 * dim + 10) * itemsize)
    return out


def check_memory(estimate: dict, what: str) -> dict:
    """Raise MemoryLimitError when sum(estimate) > the available memory; else return estimate."""
    need = float(sum(estimate.values()))
    have, source = available_bytes()
    if need > have:
        big = max(estimate, key=estimate.get)
        raise MemoryLimitError(
            f"memory: {what} needs about {human(need)} (largest: {big} {human(estimate[big])}), "
            f"available {human(have)} ({source}); use a coarser dx / fewer steps or checkpoint_every, "
            f"or override with --max-memory SIZE or {ENV}=SIZE (e.g. 64G)")
    return estimate


def check_scene_size(opts: dict, lo, hi, dx: float, dim: int | None = None, name: str = "scene",
                     tank=None) -> int:
    """Estimate the particles of a scene's fluid box [lo, hi] at spacing dx (options: graded,
    growth, kernel, h_ratio, dtype), with walls around ``tank`` = (lo, hi) (default: the fluid box),
    and refuse before allocating. Returns the particle estimate."""
    lo, hi = np.asarray(lo, np.float64), np.asarray(hi, np.float64)
    dim = dim or lo.size
    tank_ext = None if tank is None else np.asarray(tank[1], np.float64) - np.asarray(tank[0], np.float64)
    n = estimate_particles(dim, hi - lo, dx, opts.get("graded", 1.0), opts.get("growth", 1.1), tank_extents=tank_ext)
    kappa = 3.0 if opts.get("kernel") == "quintic" else 2.0
    h_ratio = max(opts.get("h_ratio") or 1.23, opts.get("h_ratio_coarse") or 0.0)
    K = neighbor_capacity(dim, kappa, h_ratio)
    itemsize = 8 if opts.get("dtype") == "float64" else 4
    check_memory(run_bytes(n, dim, K, itemsize), f"{name} at dx = {dx:.4g} (about {n:,} particles, K = {K})")
    return n


def check_rollout_memory(scene, n_steps: int, *, checkpoint_every=None, grad: bool = True, batch: int = 1,
                         capacity_h_ratio: float | None = None, remat_step: bool = False) -> dict:
    """Refuse a rollout (``grad=True``: a gradient through it, e.g. ``calibrate``) of ``batch`` members
    whose estimate exceeds the available memory. Reads only shapes and a few scalars of the scene
    (no JAX computation). Returns the estimate (bytes by array)."""
    pos = scene.particles.position
    n, dim = int(pos.shape[0]), int(pos.shape[1])
    itemsize = int(np.dtype(pos.dtype).itemsize)
    kernel = getattr(scene.scheme, "kernel", None)
    kappa = float(getattr(kernel, "support", 2.0))
    h_ratio = capacity_h_ratio or float(np.max(np.asarray(scene.params.h_ratio)))
    K = neighbor_capacity(dim, kappa, h_ratio)
    est = (grad_bytes(n, dim, K, n_steps, checkpoint_every, itemsize, remat_step) if grad
           else run_bytes(n, dim, K, itemsize))
    est = {k: v if k.startswith("runtime") else v * batch for k, v in est.items() if not k.startswith("host")}
    what = (f"{'gradient through ' if grad else ''}{n_steps} steps of {scene.name} ({n:,} particles, K = {K}"
            + (f", batch {batch}" if batch > 1 else "") + ")")
    return check_memory(est, what)


def check_list_memory(scene, nbrs, what: str = "the run") -> dict:
    """After the host allocated the neighbour list: the forward-run estimate with its actual width K
    (a graded 3D model with variable h can need several times the uniform K: coarse particles next to
    fine ones list many of them), refused before XLA tries to allocate it."""
    idx = getattr(nbrs, "idx", None)
    if idx is None or idx.ndim != 2:
        return {}
    n, K = (int(v) for v in idx.shape)
    if getattr(nbrs, "slots", None) is not None and n:  # a two-tier list: its slots per row, tail included
        K = max(K, -(-int(nbrs.slots) // n))
    dim = int(scene.particles.position.shape[1])
    itemsize = int(np.dtype(scene.particles.position.dtype).itemsize)
    return check_memory(run_bytes(n, dim, K, itemsize), f"{what} ({n} particles, a neighbour list {K} wide)")
