"""A scene: initial particles, scheme, parameters, time step and its own diagnostics.

Scenes are code (one small module each, ``scenes/<name>.py``) with documented options. The
same option names are used by ``jsph.make_scene(name, **options)`` and ``jsph run NAME --set
KEY=VALUE``. ``Scene`` itself is a plain host-side container; everything that enters jit is a
pytree inside it (``particles``, ``params``, ``scheme``).
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any, Callable

import numpy as np

from ..neighbors import AbstractNeighborSearch, make_search
from ..params import Params
from ..integrator import AbstractTimeStep
from ..scheme import Scheme
from ..state import Particles
from ._options import COMMON_OPTIONS, Option, positive  # noqa: F401  (re-exported: the scene API)


#: ``Scene.neighbor_slack`` of scenes whose flow disorders the initial lattice (measured: no reallocation with it)
DISORDER_SLACK = 1.5


@dataclasses.dataclass
class Scene:
    """Everything needed to run a simulation (host side).

    name, options (the resolved configuration, JSON-serialisable), particles (initial state,
    ordered [fluid | walls]), params (array leaves), scheme (static), dt (fixed step), t_end,
    search (neighbour search instance), diagnostics(frame) -> dict of scalars per output frame
    (frame: dict of NumPy arrays as in the HDF5 file plus 'time'), validate(h5 path) -> dict
    (the scene's validation figure, or None), reference_velocity (for the CFL dt),
    analytic_loss (optional): the scene's analytic calibration target, a jittable
    ``analytic_loss(out, p0) -> scalar`` (``out`` a rollout, ``p0`` the initial particles) with a
    ``.description`` string (see ``scenes/_analytic.py``); None where the scene has no analytic
    solution. option_spec: the documented options (name -> Option) the scene was built from.
    neighbor_slack: the driver's initial neighbour-list sizes, K = ceil(neighbor_slack * the largest count of
    the initial state) and the search's own capacities (``jsph.run.rollout``, ``run_batch`` and ``calibrate``
    take theirs as an argument, default 1.5). Default 1.25; ``DISORDER_SLACK`` = 1.5 where the flow disorders
    the initial lattice: from a lattice count of 20 the default dam break and Taylor-Green runs outgrew K = 25
    early and reallocated once (a second full compile), with K = 30 they do not; so did hysing_tc1 (its
    largest count grows 20 -> 28 as the bubble rises: the rising-bubble scenes take 1.5 since session 19).
    Pair work grows with K, so scenes that keep their lattice keep 1.25. neighbor_tiers: 2 lets the driver split the list into two tiers
    where that saves pair work (``jsph.neighbors._tiers``), 1 keeps one [N, K] matrix, "auto" (default) takes 2
    for runs of >= 5e7 particle-steps (``driver.chunk.TIERS_MIN_PARTICLE_STEPS``: the tiers compile longer).
    """

    name: str
    options: dict
    particles: Particles
    params: Params
    scheme: Scheme
    dt: float
    t_end: float
    search: AbstractNeighborSearch
    diagnostics: Callable[[dict], dict] = lambda frame: {}
    validate: Callable[[str], dict | None] = lambda path: None
    description: str = ""
    analytic_loss: Any = None
    option_spec: dict = dataclasses.field(default_factory=dict)
    time_step: AbstractTimeStep | None = None
    motions: tuple = ()
    neighbor_slack: float = 1.25
    neighbor_tiers: int | str = "auto"

    @property
    def stepper(self) -> AbstractTimeStep:
        """The time-step control of a run: ``time_step`` if set, else from the options ``time_step``
        (adaptive: ``AdaptiveStep(cfl)``; fixed: ``FixedStep(dt)``, the scene's reference step)."""
        if self.time_step is not None:
            return self.time_step
        from ..integrator import AdaptiveStep, FixedStep

        if self.options.get("time_step", "adaptive") == "fixed":
            return FixedStep(float(self.dt))
        dt_max = float(self.options.get("dt_max", 0.0)) or math.inf
        return AdaptiveStep(cfl=float(self.options.get("cfl", 0.25)), dt_max=dt_max)

    @property
    def n_particles(self) -> int:
        return self.particles.n

    @property
    def n_steps(self) -> int:
        return int(math.ceil(self.t_end / self.dt - 1e-9))

    def with_params(self, **changes) -> "Scene":
        """A copy with some parameter leaves replaced (e.g. ``alpha=0.05``)."""
        import equinox as eqx
        import jax.numpy as jnp

        import jax

        from ..checks import check_param_names, check_param_values

        params = self.params
        check_param_names(changes, [f.name for f in dataclasses.fields(params)], where="with_params")
        for k, v in changes.items():
            if not isinstance(v, jax.core.Tracer):  # concrete values: the ranges of jsph.checks.PARAM_RANGES
                check_param_values(k, v, where="with_params")
            leaf = getattr(params, k)
            value = jnp.asarray(v, leaf.dtype)
            if k == "h_ratio" and value.shape in ((), (2,)):
                pass  # a scalar or a (fine, coarse) pair, whatever the scene had
            elif value.size != leaf.size:
                raise ValueError(f"{k}: expected {leaf.size} value(s) (shape {leaf.shape}), got shape {value.shape}")
            else:
                value = value.reshape(leaf.shape)
            params = eqx.tree_at(lambda p, k=k: getattr(p, k), params, value)
        return dataclasses.replace(self, params=params)

    def with_h_levels(self, fine: float, coarse: float) -> "Scene":
        """A copy with a two-level smoothing-length ratio: ``params.h_ratio = [fine, coarse]``
        (see ``physics.smoothing_length.h_ratio_field``) and the particles' h set from it."""
        import equinox as eqx

        new = self.with_params(h_ratio=(fine, coarse))
        h = new.scheme.smoothing_length(new.particles, new.params)
        return dataclasses.replace(new, particles=eqx.tree_at(lambda q: q.h, new.particles, h))


def stable_dt(*, h_min: float, c0: float, u_ref: float, nu: float = 0.0, g: float = 0.0,
              cfl: float = 0.25) -> float:
    """Fixed time step from the CFL, viscous and body-force limits (Monaghan 1992; Morris 1997):
    dt = min(cfl h/(c0 + u_ref), 0.125 h^2/nu, 0.25 sqrt(h/g))."""
    limits = [cfl * h_min / (c0 + u_ref)]
    if nu > 0:
        limits.append(0.125 * h_min**2 / nu)
    if g > 0:
        limits.append(0.25 * math.sqrt(h_min / g))
    return float(min(limits))


#: ``nnps=auto`` picks the balanced ADT for graded models of at least this many particles (``auto_nnps``)
AUTO_ADT_MIN_PARTICLES = 4000


def auto_nnps(spacing, graded: float = 1.0) -> str:
    """``nnps=auto``: the balanced ADT for a graded model (the scene's ``graded`` > 1, or spacings that differ
    by 2x or more in a model built by hand) of at least ``AUTO_ADT_MIN_PARTICLES`` particles, else the
    improved linked list. (Walls at a spacing of their own, e.g. the 3D dam break's 0.08 against the fluid's
    0.1, are not a graded model: the cell list's cells are then barely larger than needed.)

    Measured (``experiments/bench_graded.py``, docs/benchmarks.md): on graded models the improved linked
    list's cells are sized by the coarsest h; at the dam break's a/80 (4,383 particles) its search costs 1.4
    ms per step against the ADT's 0.16, a whole `jsph run` 217-235 s CPU against 138-156 s (the uniform run
    221-226 s); on the 15.7k-particle graded wedge 72-80 ms per step against 5.4-6.0. But the ADT compiles ~3.5x longer (5 vs 1.5 s
    per build program; a run compiles two): at the default 1,037-particle graded dam break the run took 27-30
    s with the ADT against 21 s with the cell list. On uniform sets the cell list is also 1.5-1.7x faster
    per build (docs/tables/bench_nnps.md)."""
    s = np.asarray(spacing)
    varied = graded > 1.0 or (s.size > 0 and float(s.max()) >= 2.0 * float(s.min()))
    return "adt" if varied and s.size >= AUTO_ADT_MIN_PARTICLES else "improved_linked_list"


def make_search_for(method: str, box, *, kappa: float, h_min: float, skin_fraction: float, pair_h: str):
    return make_search(method, box, kappa=kappa, skin=skin_fraction * h_min, pair_h=pair_h)
