"""Scene options: the ``Option`` spec, the options every scene has, resolving and range checks.

Light on purpose (math and NumPy only, no JAX): a scene module's options, its resolution and its size
check (``jsph.memory``) run before JAX is imported, so a hopeless request (``--dx 1e-6``) is refused at
once, and ``jsph options`` / ``jsph scenes`` answer without loading the solver.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any, Callable

import numpy as np

from ..checks import ValidationError, finite_number

def accepts(parse):
    """An Option check from a parser: True where ``parse(value)`` does not raise ValueError."""
    def ok(value) -> bool:
        try:
            parse(value)
        except ValueError:
            return False
        return True

    return ok


def _points_ok(text: str) -> bool:
    from ..checks import parse_points

    return accepts(parse_points)(text)


#: the neighbour searches (``jsph.neighbors.METHODS``; the same names, checked by tests/test_layers.py)
NNPS_METHODS = ("adt", "all_pairs", "improved_linked_list", "linked_list")


@dataclasses.dataclass(frozen=True)
class Option:
    """One documented scene option: default value, Python type, help line and validity check; ``legacy``: the
    value that reproduces a resolved case file written before the option existed (None: the default does;
    ``jsph.cli.scene_from_case`` fills it in for such files)."""

    default: Any
    type: type
    help: str
    check: Callable[[Any], bool] | None = None
    valid: str = ""
    legacy: Any = None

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


def with_legacy(spec: dict, options: dict) -> tuple[dict, list[str]]:
    """(options, notes) for a resolved case file: it holds every option its scene had when it was written, so an
    option it lacks is newer than the file, and the option's ``legacy`` value is what the file ran with."""
    out, notes = dict(options), []
    for key, opt in spec.items():
        if key not in out and opt.legacy is not None:
            out[key] = opt.legacy
            notes.append(f"{key}: not in this case file (written before the option existed): {opt.legacy!r}, what "
                         f"it ran with (the default is now {opt.default!r})")
    return out, notes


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


def pressure_form_option(default: str) -> Option:
    """The ``pressure`` option of scenes that offer both pressure-gradient forms
    (``physics.pressure.PRESSURE_FORMS``)."""
    return Option(default, str, "pressure gradient: symmetric (the seed's momentum-conserving (p_i + p_j) "
                  "form) or difference (-sum V_j (p_j - p_i) grad W / rho_i, exact for a uniform pressure, not "
                  "momentum-conserving, needs a shift; physics.pressure.DifferencePressureGradient)",
                  lambda v: v in ("difference", "symmetric"), "difference | symmetric")


#: options every scene has (scene modules add their own)
COMMON_OPTIONS: dict[str, Option] = {
    "dx": Option(0.0, float, "particle spacing (0 = the scene's default)", lambda v: v >= 0 and math.isfinite(v),
                 "dx > 0 (0 selects the default)"),
    "t_end": Option(0.0, float, "end time (0 = the scene's default)", lambda v: v >= 0 and math.isfinite(v),
                    "t_end > 0 (0 selects the default)"),
    "dtype": Option("float32", str, "float32 or float64", lambda v: v in ("float32", "float64"),
                    "float32 | float64"),
    "nnps": Option("auto", str, "neighbour search method: auto (adt on a graded model of >= 4000 particles, whose "
                   "cost is flat in the stretching ratio; else improved_linked_list: faster on uniform sets and "
                   "quicker to compile: docs/nnps.md) | " + " | ".join(NNPS_METHODS), None, ""),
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
    "probes": Option("", str, "pressure probes at points 'x,y;x,y' (3D 'x,y,z;...') [m]: Shepard-normalised "
                     "kernel interpolation of the fluid pressure -> /diagnostics/probe_pressure",
                     lambda v: _points_ok(v), "'' or points 'x,y;x,y' (3D 'x,y,z;...') of finite coordinates"),
    "body_probes": Option("", str, "pressure probes that move with the first rigid body: points 'x,y;x,y' [m] "
                          "given where they are at t = 0 (e.g. on the body's surface); columns after `probes`",
                          lambda v: _points_ok(v), "'' or points 'x,y;x,y' (3D 'x,y,z;...') of finite coordinates"),
    "probe_dt": Option(0.0, float, "probe sampling interval [s] (0 = at every output frame)", lambda v: v >= 0,
                       "probe_dt >= 0 (0 = every frame)"),
    "skin": Option(0.25, float, "Verlet skin as a fraction of the smallest h (0 = rebuild every step)",
                   lambda v: 0 <= v <= 2, "0 <= skin <= 2"),
}


def resolve_options(name: str, own: dict[str, Option], given: dict) -> dict:
    """Merge defaults with ``given``; unknown keys and ill-typed values raise ValueError."""
    spec = {**COMMON_OPTIONS, **own}
    unknown = sorted(set(given) - set(spec))
    if unknown:
        raise ValueError(f"scene {name!r}: unknown option(s) {', '.join(unknown)}; valid: {', '.join(sorted(spec))}")
    out = {k: o.default for k, o in spec.items()}
    for k, v in given.items():
        out[k] = spec[k].parse(k, v)
    if out["nnps"] not in NNPS_METHODS + ("auto",):
        raise ValueError(f"nnps: unknown method {out['nnps']!r}; valid: auto, {', '.join(sorted(NNPS_METHODS))}")
    return out


def check_resolution(name: str, dx: float, length: float, minimum: int):
    if not 1e-9 <= dx <= 1e6:  # float32 kernel sums 1/h^d and dt ~ h/c0 stay representable (jsph.checks)
        raise ValueError(f"dx: {dx:.4g} is out of range; valid: 1e-9 <= dx <= 1e6 m (scale the scene's lengths, "
                         f"e.g. {length:.4g} m, so that dx is in range)")
    if length / dx < minimum:
        raise ValueError(f"dx: {dx} is too coarse for scene {name!r}: need dx <= {length / minimum:.4g} "
                         f"(at least {minimum} particles across {length:g})")


def preflight(name: str, opts: dict, lo, hi, dx: float, *, length: float, minimum: int, tank=None):
    """The checks a scene runs before it imports the solver: ``dx`` in range and fine enough
    (``check_resolution``), and the memory estimate of its fluid box [lo, hi] at ``dx`` with walls
    around ``tank`` = (lo, hi) (``jsph.memory.check_scene_size``: refuses with the estimate and
    the available memory)."""
    from ..memory import check_scene_size

    check_resolution(name, dx, length, minimum)
    check_scene_size(opts, lo, hi, dx, name=name, tank=tank)
