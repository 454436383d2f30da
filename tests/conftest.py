"""Shared test set-up: float64 enabled for the session, one per-dtype tolerance table, helpers.

x64 is switched on once here, before any test builds an array, so that float64 tests really
run in float64 (``jnp.float64`` silently means float32 otherwise). Float32 tests still run in
float32: every array in jsph is created with an explicit dtype (``tests/test_conservation.py``
checks that a float32 run stays float32 with x64 on).

Tolerances live in ``TOL`` only; a test picks its row with ``tol(dtype)``.
"""

from __future__ import annotations

import os

import jax

jax.config.update("jax_enable_x64", True)
# the persistent compilation cache stays off in the tests whatever the developer's environment says:
# jaxlib 0.10.1 segfaulted writing an entry inside a long test worker (jsph/compile_cache.py); subprocesses
# inherit this, tests/test_compile_cache.py sets its own
os.environ["JSPH_COMPILE_CACHE"] = "0"

import numpy as np
import pytest

#: per-dtype tolerances (one table for the whole suite)
#:   eps          machine epsilon
#:   sym          pair antisymmetry |F_ij + F_ji| / max|F| (pair sums evaluated twice, in both rows)
#:   momentum     |sum m v (t) - sum m v (0)| / sum m |v| after a short run
#:   jit          jitted vs op-by-op (``jax.disable_jit``) evaluation, relative to the field's max
#:                (measured 1e-7..8e-6 in float32 on 22.5k particles; a miscompile gives O(1))
TOL = {
    "float32": {
        "eps": float(np.finfo(np.float32).eps),
        "sym": 1e-6,
        "momentum": 1e-5,
        "jit": 5e-5,
    },
    "float64": {
        "eps": float(np.finfo(np.float64).eps),
        "sym": 1e-14,
        "momentum": 1e-13,
        "jit": 1e-12,
    },
}


@pytest.fixture(autouse=True, scope="module")
def _release_compiled_programs():
    """After each test module: drop JAX's in-process caches of traced and compiled programs. A test worker
    otherwise keeps every executable of every module it ran (hundreds), and jaxlib 0.10.1 crashed
    intermittently inside XLA compilation in such workers (docs/reliability.md); programs are rarely
    shared across modules, so this costs few recompiles."""
    yield
    jax.clear_caches()


def tol(dtype) -> dict:
    """The tolerance row for ``dtype`` (a NumPy/JAX dtype or its name)."""
    return TOL[np.dtype(dtype).name]


DTYPES = ("float32", "float64")


@pytest.fixture(params=DTYPES)
def dtype(request):
    return request.param


@pytest.fixture
def outdir(tmp_path):
    """A fresh output directory for a run."""
    d = tmp_path / "out"
    d.mkdir()
    return str(d)


def run_quiet(scene, out, **kw):
    """``jsph.simulate`` without progress bar or PNG (tests never need the picture)."""
    from jsph import simulate

    kw.setdefault("progress", False)
    kw.setdefault("png", False)
    return simulate(scene, out=out, **kw)


def reference_available() -> bool:
    try:
        from jsph.reference import reference_dir

        reference_dir()
        return True
    except FileNotFoundError:
        return False


needs_reference = pytest.mark.skipif(
    not reference_available() and not os.environ.get("JSPH_REFERENCE"),
    reason="../shared/reference not found (set JSPH_REFERENCE)",
)


def wcsph(box, n_fluid: int, n_wall: int = 0, *, artificial_viscosity: bool = True, laminar_viscosity: bool = False,
          density_diffusion: bool = False, energy: bool = False, shifting: bool = False, **models):
    """The standard WCSPH scheme with the terms named by the switches (public API only)."""
    from jsph import (ArtificialViscosity, Continuity, DensityDiffusion, EnergyEquation, LaminarViscosity, Layout,
                      ParticleShifting, PressureGradient, Scheme, wcsph_stages)

    terms = [Continuity()] + [DensityDiffusion()] * density_diffusion + [PressureGradient()]
    terms += [ArtificialViscosity()] * artificial_viscosity + [LaminarViscosity()] * laminar_viscosity
    terms += [EnergyEquation()] * energy + [ParticleShifting()] * shifting
    return Scheme(box=box, layout=Layout.from_counts(n_fluid, n_wall), stages=wcsph_stages(terms, walls=n_wall > 0),
                  **models)


def evaluate(scheme, p, nbrs, params, v, dt=None):
    """(particles, acceleration [N, d] (zero on walls), energy rate, shift) of one ``scheme.rhs``."""
    import jax.numpy as jnp

    p2, d = scheme.rhs(p, nbrs, params, v, dt)
    acc = jnp.zeros((p.n, p.dim), v.dtype).at[: scheme.n_fluid].set(d.acceleration)
    return p2, acc, d.energy_rate, d.shift
