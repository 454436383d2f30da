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

from ..checks import ValidationError, finite_number
from ..neighbors import AbstractNeighborSearch, make_search
from ..params import Params
from ..integrator import AbstractTimeStep
from ..scheme import Scheme
from ..state import Particles


@dataclasses.dataclass(frozen=True)
class Option:
    """One documented scene option: default value, Python type, help line and validity check."""

    default: Any
    type: type
    help: str
    check: Callable[[Any], bool] | None = None
    valid: str = ""

    def parse(self, name: str, value):
        if isinstance(value, str) and self.type is not str:
            try:
                value = _parse_str(value, self.type)
            except ValueError:
                raise ValueError(f"--set {name}: expected {self.type.__name__}, got {value!r}") from None
        elif self.type is float and isinstance(value, (int, np.integer)) and not isinstance(value, bool):
            value = float(value)
        if self.type is float and isinstance(value, (float, np.floating)):
            value = float(value)
        if not isinstance(value, self.type) or (self.type is int and isinstance(value, bool)):
            raise ValueError(f"{name}: expected {self.type.__name__}, got {type(value).__name__} {value!r}")
        if self.type is float and not finite_number(value):  # inf/nan never pass (jsph.checks)
            raise ValidationError(f"{name}: {value!r} is out of range; valid: {self.valid or 'a finite number'}")
        if self.check is not None and not self.check(value):
            raise ValidationError(f"{name}: {value!r} is out of range; valid: {self.valid}")
        return value


def _parse_str(s: str, typ):
    if typ is bool:
        if s.lower() in ("1", "true", "yes", "on"):
            return True
        if s.lower() in ("0", "false", "no", "off"):
            return False
        raise ValueError(s)
    return typ(s)


def positive(v):
    return v > 0 and math.isfinite(v)


#: options every scene has (scene modules add their own)
COMMON_OPTIONS: dict[str, Option] = {
    "dx": Option(0.0, float, "particle spacing (0 = the scene's default)", lambda v: v >= 0 and math.isfinite(v),
                 "dx > 0 (0 selects the default)"),
    "t_end": Option(0.0, float, "end time (0 = the scene's default)", lambda v: v >= 0 and math.isfinite(v),
                    "t_end > 0 (0 selects the default)"),
    "dtype": Option("float32", str, "float32 or float64", lambda v: v in ("float32", "float64"),
                    "float32 | float64"),
    "nnps": Option("improved_linked_list", str, "neighbour search method", None, ""),
    "kernel": Option("cubic", str, "smoothing kernel: cubic | wendland | quintic",
                     lambda v: v in ("cubic", "wendland", "quintic"), "cubic | wendland | quintic"),
    "h_ratio": Option(0.0, float, "h / dx (0 = the kernel's default, 1.23 for the cubic spline)",
                      lambda v: v == 0 or 0.5 <= v <= 3.0, "0 or 0.5 <= h_ratio <= 3"),
    "h_ratio_coarse": Option(0.0, float, "h / dx at the coarsest level of a graded model (0 = h_ratio everywhere); "
                             "h/dx then varies log-linearly with the spacing from h_ratio (finest) to this value",
                             lambda v: v == 0 or 0.5 <= v <= 3.0, "0 or 0.5 <= h_ratio_coarse <= 3"),
    "graded": Option(1.0, float, "stretching ratio dx_max/dx_min of the particle diffusion model (1 = uniform; "
                     "dx is then dx_min; each scene documents its region of interest)",
                     lambda v: 1.0 <= v <= 100.0, "1 <= graded <= 100"),
    "growth": Option(1.1, float, "spacing growth factor between neighbouring layers of a graded model",
                     lambda v: 1.0 < v <= 2.0, "1 < growth <= 2"),
    "h_mode": Option("fixed", str, "constant | fixed | adaptive smoothing length",
                     lambda v: v in ("constant", "fixed", "adaptive"), "constant | fixed | adaptive"),
    "h_average": Option("mean", str, "pair average: mean (h_ij = (h_i+h_j)/2) | kernel (W averaged)",
                        lambda v: v in ("mean", "kernel"), "mean | kernel"),
    "time_step": Option("adaptive", str, "adaptive (dt from the CFL, viscous, force and surface-tension limits "
                        "every step) | fixed (the scene's reference dt: bit-reproducible)",
                        lambda v: v in ("adaptive", "fixed"), "adaptive | fixed"),
    "cfl": Option(0.25, float, "acoustic CFL number of the adaptive step: dt = cfl min h/(c + |v|)",
                  lambda v: 0 < v <= 1, "0 < cfl <= 1"),
    "dt_max": Option(0.0, float, "cap of the adaptive step [s] (0 = no cap)", lambda v: v >= 0, "dt_max >= 0"),
    "skin": Option(0.25, float, "Verlet skin as a fraction of the smallest h (0 = rebuild every step)",
                   lambda v: 0 <= v <= 2, "0 <= skin <= 2"),
}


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


def make_search_for(method: str, box, *, kappa: float, h_min: float, skin_fraction: float, pair_h: str):
    return make_search(method, box, kappa=kappa, skin=skin_fraction * h_min, pair_h=pair_h)
