"""One validation layer for the CLI and the Python API: same ranges, same one-line messages.

Every check raises :class:`ValidationError` (a ``ValueError``) whose message is ONE line of the form
``NAME: VALUE is out of range; valid: RANGE`` (or ``NAME: expected ..., got ...``), so the CLI prints
``jsph: error: <message>`` and exits with status 2, and the API raises the same text.

Layer: imports only the standard library and NumPy (no JAX work at import), so anything from the
scene options up to the CLI may call it. Parameter ranges (``PARAM_RANGES``) are the physical
validity ranges of the ``Params`` leaves; the scene options use the same numbers.

Public checks (where each is called: see docs/reliability.md):
    finite_number(v) -> bool                   a real, finite, not-bool number (scene Option checks)
    check_number(name, v, lo=, hi=, ...)       a finite real in a range -> float
    check_int(name, v, lo=, hi=)               an integer (not bool, not float) in a range -> int
    check_param_names(given, names, where=)    names of Params leaves (with_params / sweep / calibrate)
    check_param_values(name, value)            a Params leaf value: real, finite, in PARAM_RANGES[name]
    check_simulate_args(...), check_rollout_args(...), check_run_batch_args(...),
    check_calibrate_args(...), check_find_pairs_inputs(...)
"""

from __future__ import annotations

import math
import numbers
import os

import numpy as np


class ValidationError(ValueError):
    """Bad input: a one-line message naming the parameter, its value and the valid range."""


def _show(value) -> str:
    text = repr(value)
    text = " ".join(text.split())  # one line, whatever the value's repr
    return text if len(text) <= 60 else text[:57] + "..."


def fail(name: str, value, valid: str) -> None:
    """Raise ``ValidationError('NAME: VALUE is out of range; valid: VALID')``."""
    raise ValidationError(f"{name}: {_show(value)} is out of range; valid: {valid}")


def expected(name: str, what: str, value) -> None:
    """Raise ``ValidationError('NAME: expected WHAT, got TYPE VALUE')``."""
    raise ValidationError(f"{name}: expected {what}, got {type(value).__name__} {_show(value)}")


def finite_number(v) -> bool:
    """True for a real, finite number that is not a bool (the scene options' float check)."""
    return (isinstance(v, numbers.Real) and not isinstance(v, (bool, np.bool_)) and math.isfinite(float(v)))


def _range_text(lo, hi, lo_open, hi_open, symbol: str = "x") -> str:
    if lo is not None and hi is not None:
        return f"{lo:g} {'<' if lo_open else '<='} {symbol} {'<' if hi_open else '<='} {hi:g}"
    if lo is not None:
        return f"{'>' if lo_open else '>='} {lo:g}"
    if hi is not None:
        return f"{'<' if hi_open else '<='} {hi:g}"
    return "a finite number"


def check_number(name: str, value, *, lo=None, hi=None, lo_open=False, hi_open=False, valid: str | None = None) -> float:
    """A finite real number in [lo, hi] (open ends with ``lo_open`` / ``hi_open``) -> float."""
    text = valid or _range_text(lo, hi, lo_open, hi_open, name.lstrip("-").split()[-1])
    if isinstance(value, str) or not finite_number(value):
        if isinstance(value, numbers.Real) and not isinstance(value, (bool, np.bool_)):
            fail(name, value, text)  # nan / inf
        expected(name, f"a finite number ({text})", value)
    v = float(value)
    if lo is not None and (v < lo or (lo_open and v == lo)):
        fail(name, value, text)
    if hi is not None and (v > hi or (hi_open and v == hi)):
        fail(name, value, text)
    return v


def check_int(name: str, value, *, lo=None, hi=None) -> int:
    """An integer (Python or NumPy; not bool, not float) in [lo, hi] -> int."""
    text = _range_text(lo, hi, False, False)
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Integral):
        expected(name, f"an integer ({text})", value)
    v = int(value)
    if (lo is not None and v < lo) or (hi is not None and v > hi):
        fail(name, value, text)
    return v


# -- Params leaves --------------------------------------------------------------------------------

#: physical validity range of each Params leaf: (lo, hi, lo_open); None = unbounded on that side.
#: h_ratio and alpha match the scene options (0.5..3, 0..2); gamma >= 1 (Tait); c0, rho0 > 0.
PARAM_RANGES: dict[str, tuple] = {
    "h_ratio": (0.5, 3.0, False),
    "alpha": (0.0, 2.0, False),
    "beta": (0.0, 4.0, False),
    "c0": (0.0, None, True),
    "rho0": (0.0, None, True),
    "gamma": (1.0, None, False),
    "viscosity": (0.0, None, False),
    "background_pressure": (0.0, None, False),
    "gravity": (None, None, False),
    "delta": (0.0, 1.0, False),
    "surface_tension": (0.0, None, False),
    "shifting": (0.0, 1.0, False),
    "body_mass": (0.0, None, True),
    "body_inertia": (None, None, False),  # symmetric positive definite per body (checked below)
    "body_velocity": (None, None, False),
    "body_angular_velocity": (None, None, False),
    "body_orientation": (None, None, False),  # a quaternion must not be 0 (checked below)
}


def check_param_names(given, names, *, where: str = "with_params") -> list[str]:
    """``given`` (iterable of names) are distinct members of ``names`` (the Params leaves) -> list."""
    given = list(given)
    names = list(names)
    for k in given:
        if not isinstance(k, str) or k not in names:
            raise ValidationError(f"{where}: {_show(k)} is not a parameter; valid: {', '.join(names)}")
    return check_unique(given, f"{where}: parameter")


def check_unique(items, name: str) -> list:
    """``items`` has no repeated entry (e.g. ``jsph calibrate --param h_ratio --param h_ratio``)."""
    items = list(items)
    seen = set()
    for k in items:
        if k in seen:
            raise ValidationError(f"{name}: {_show(k)} given more than once; valid: distinct names")
        seen.add(k)
    return items


def spd(m) -> bool:
    """Every matrix of m [..., r, r] finite, symmetric and positive definite (an inertia tensor)."""
    m = np.asarray(m, np.float64)
    return bool(np.all(np.isfinite(m)) and np.allclose(m, np.swapaxes(m, -1, -2))
                and np.all(np.linalg.eigvalsh(m) > 0))


def check_param_values(name: str, value, *, where: str | None = None) -> np.ndarray:
    """A value (scalar or array) for the Params leaf ``name``: real, finite, inside PARAM_RANGES[name].

    Returns it as a float64 NumPy array (host side; never call on traced values)."""
    label = f"{where} {name}" if where else name
    lo, hi, lo_open = PARAM_RANGES.get(name, (None, None, False))
    text = _range_text(lo, hi, lo_open, False, name)
    if isinstance(value, (str, bytes)) or value is None:
        expected(label, f"a number ({text})", value)
    try:
        arr = np.asarray(value)
    except (TypeError, ValueError):  # ragged lists etc.
        expected(label, f"a number or array of numbers ({text})", value)
    if arr.dtype == object or arr.dtype.kind not in "biuf":
        if arr.dtype.kind == "c":
            raise ValidationError(f"{label}: complex values are not accepted, got {_show(value)}; valid: {text}")
        expected(label, f"a number or array of numbers ({text})", value)
    if arr.dtype.kind == "b":
        expected(label, f"a number ({text})", value)
    a = arr.astype(np.float64)
    bad = ~np.isfinite(a)
    if lo is not None:
        bad |= (a <= lo) if lo_open else (a < lo)
    if hi is not None:
        bad |= a > hi
    if bad.any():
        fail(label, value if a.ndim == 0 else a[bad].ravel()[0].item(), text)
    if name == "body_inertia" and a.size:
        r = a.shape[-1] if a.ndim >= 2 else 1  # [B, r, r] (2D: r = 1); a flat list: one moment per body
        if a.size % (r * r) or not spd(a.reshape(-1, r, r)):
            raise ValidationError(f"{label}: must be symmetric positive definite per body (about the centre of "
                                  f"mass), got {_show(value)}; valid: moments > 0")
    if name == "body_orientation" and a.size and a.size % 4 == 0 and a.ndim >= 1 and a.shape[-1] == 4:
        if np.any(np.linalg.norm(a.reshape(-1, 4), axis=1) == 0):
            raise ValidationError(f"{label}: a quaternion of norm 0 is no rotation; valid: (w, x, y, z) != 0")
    return a


# -- run arguments --------------------------------------------------------------------------------

def check_n_steps(n_steps, name: str = "n_steps") -> int:
    return check_int(name, n_steps, lo=1)


def check_out_dir(out, name: str = "out") -> str:
    """``out`` names a directory that exists or can be made (not an existing file)."""
    if not isinstance(out, (str, os.PathLike)):
        expected(name, "a directory path (str)", out)
    out = os.fspath(out)
    if out == "":
        expected(name, "a non-empty directory path", out)
    if os.path.exists(out) and not os.path.isdir(out):
        raise ValidationError(f"{name}: {out!r} exists and is not a directory; valid: a directory path")
    parent = os.path.dirname(os.path.abspath(out))
    while parent and not os.path.exists(parent):
        parent = os.path.dirname(parent)
    if os.path.isdir(out) and not os.access(out, os.W_OK):
        raise ValidationError(f"{name}: directory {out!r} is not writable")
    if not os.path.isdir(out) and parent and (not os.path.isdir(parent) or not os.access(parent, os.W_OK)):
        raise ValidationError(f"{name}: cannot create {out!r} (parent {parent!r} is not a writable directory)")
    return out


def check_simulate_args(*, t_end=None, n_frames=50, out="results", resume=False, progress=True, png=True) -> dict:
    """Arguments of ``jsph.simulate`` (and ``jsph run``): t_end > 0 finite or None, n_frames >= 1
    integer, out a directory path, resume / progress / png bools. Returns them normalised."""
    if t_end is not None:
        t_end = check_number("t_end", t_end, lo=0.0, lo_open=True)
    n_frames = check_int("n_frames", n_frames, lo=1)
    out = check_out_dir(out)
    for k, v in (("resume", resume), ("progress", progress), ("png", png)):
        if not isinstance(v, (bool, np.bool_)):
            expected(k, "True or False", v)
    return {"t_end": t_end, "n_frames": n_frames, "out": out}


def _check_segments(n_steps: int, checkpoint_every, save_every):
    if isinstance(checkpoint_every, str):
        if checkpoint_every != "auto":
            raise ValidationError(f"checkpoint_every: {checkpoint_every!r} is not valid; valid: 'auto', None, an "
                                  f"integer 1..{n_steps} or a tuple of them")
        checkpoint_every = None
    if checkpoint_every is not None and not (isinstance(checkpoint_every, numbers.Integral)
                                             and not isinstance(checkpoint_every, bool) and checkpoint_every == 0):
        ks = checkpoint_every if isinstance(checkpoint_every, (tuple, list)) else (checkpoint_every,)
        for k in ks:  # (0 alone = no checkpointing, as in the run core)
            check_int("checkpoint_every", k, lo=1, hi=n_steps)
    if save_every is not None:
        s = check_int("save_every", save_every, lo=1, hi=n_steps)
        if n_steps % s:
            raise ValidationError(f"save_every: {s} does not divide n_steps = {n_steps}; valid: a divisor of n_steps")


def _is_scene(scene) -> bool:
    return all(hasattr(scene, k) for k in ("particles", "params", "scheme", "dt", "search"))


def check_scene(scene, name: str = "scene"):
    if not _is_scene(scene):
        expected(name, "a jsph Scene (jsph.make_scene(...))", scene)
    return scene


def check_rollout_args(scene, params=None, n_steps=None, *, checkpoint_every=None, save_every=None,
                       params_type=None) -> int | None:
    """``jsph.rollout(scene, params, n_steps, ...)``: a Scene, params None or a Params pytree
    (``params_type``: the class to compare with, else the scene's params' class), n_steps an
    integer >= 1 (or None: the scene's), checkpoint_every / save_every dividing it."""
    check_scene(scene)
    cls = params_type or type(scene.params)
    if params is not None and not isinstance(params, cls):
        expected("params", f"a {cls.__name__} pytree like scene.params (or None)", params)
    if n_steps is None:
        return None
    n = check_n_steps(n_steps)
    _check_segments(n, checkpoint_every, save_every)
    return n


def check_run_batch_args(scene, params_batch=None, n_steps=None, *, chunk=None, params_type=None) -> int | None:
    """``jsph.run_batch``: as :func:`check_rollout_args`, chunk "auto", None or an integer >= 1."""
    n = check_rollout_args(scene, params_batch, n_steps, params_type=params_type)
    ok = chunk is None or chunk == "auto" or (isinstance(chunk, numbers.Integral)
                                               and not isinstance(chunk, (bool, np.bool_)) and chunk >= 1)
    if not ok:
        expected("chunk", '"auto", None or an integer >= 1', chunk)
    return n


def check_calibrate_args(scene, params_to_fit, target, *, iterations=30, learning_rate=0.2, n_steps=None,
                         bounds=None, init=None, checkpoint_every=None) -> list[str]:
    """``jsph.calibrate``: names distinct Params leaves, a target ("analytic", a file path or a
    target object), iterations >= 1, learning_rate > 0, bounds {name: (lo, hi)} with lo < hi inside
    the leaf's PARAM_RANGES, init values in range. Returns the list of names."""
    check_scene(scene)
    names = [params_to_fit] if isinstance(params_to_fit, str) else list(params_to_fit or [])
    if not names:
        expected("params_to_fit", "one or more parameter names", params_to_fit)
    fields = list(getattr(scene.params, "__dataclass_fields__", PARAM_RANGES))
    check_param_names(names, fields, where="params_to_fit")
    if target is None or not (isinstance(target, (str, os.PathLike)) or callable(target)):
        expected("target", "'analytic', a .csv/.h5 path or a target object", target)
    check_int("iterations", iterations, lo=1)
    check_number("learning_rate", learning_rate, lo=0.0, lo_open=True)
    if n_steps is not None:
        n = check_n_steps(n_steps)
        _check_segments(n, checkpoint_every, None)
    for k, b in dict(bounds or {}).items():
        if k not in names:
            raise ValidationError(f"bounds: {k!r} is not a fitted parameter; fitted: {', '.join(names)}")
        check_bounds(k, b)
    for k, v in dict(init or {}).items():
        if k not in names:
            raise ValidationError(f"init: {k!r} is not a fitted parameter; fitted: {', '.join(names)}")
        check_param_values(k, v, where="init")
    return names


def check_bounds(name: str, b) -> tuple[float, float]:
    """(lo, hi) with lo finite, lo < hi (hi may be inf / None), inside PARAM_RANGES[name]."""
    label = f"bounds {name}"
    try:
        lo, hi = b
    except (TypeError, ValueError):
        expected(label, "a pair (lo, hi)", b)
    hi = math.inf if hi is None else hi
    if not finite_number(lo) or not isinstance(hi, numbers.Real) or math.isnan(float(hi)):
        expected(label, "numbers lo < hi (hi may be inf)", b)
    if not float(lo) < float(hi):
        raise ValidationError(f"{label}: lo = {lo} is not below hi = {hi}; valid: lo < hi")
    plo, phi, lo_open = PARAM_RANGES.get(name, (None, None, False))
    if (plo is not None and (lo < plo or (lo_open and lo == plo))) or (phi is not None and hi > phi):
        fail(label, (lo, hi), f"inside {_range_text(plo, phi, lo_open, False)}")
    return float(lo), float(hi)


# -- neighbour search inputs ----------------------------------------------------------------------

def check_find_pairs_inputs(position, h, kappa, method, methods=None):
    """``find_pairs`` inputs -> (x [N, d] float array, h [N] float array, kappa float).

    position: real floating or integer array [N, d], d in 1..3, finite (complex refused); h: a
    scalar or [N] (also [N, 1]) real, finite, > 0; kappa: finite > 0 for every method; method: a
    name in ``methods``."""
    if methods is not None and method not in methods:
        raise ValidationError(f"method: unknown {_show(method)}; valid: {', '.join(sorted(methods))}")
    x = _real_array("positions", position)
    if x.ndim != 2 or not 1 <= x.shape[1] <= 3:
        raise ValidationError(f"positions: expected shape [N, d] with d in 1..3, got {x.shape}")
    if not np.all(np.isfinite(x)):
        raise ValidationError(f"positions: contains {int(np.sum(~np.isfinite(x)))} NaN/inf values; valid: finite")
    n = x.shape[0]
    hh = _real_array("h", h)
    if hh.ndim == 2 and hh.shape == (n, 1):
        hh = hh[:, 0]
    if hh.ndim > 1 or (hh.ndim == 1 and hh.shape[0] != n):
        raise ValidationError(f"h: expected a scalar or shape ({n},) (one per point), got shape {hh.shape}")
    if hh.size and not (np.all(np.isfinite(hh)) and np.all(hh > 0)):
        bad = hh[~(np.isfinite(hh) & (hh > 0))].ravel()[0]
        fail("h", bad.item(), "finite h > 0")
    k = check_number("kappa", kappa, lo=0.0, lo_open=True)
    dtype = x.dtype if x.dtype.kind == "f" else np.float64
    return x.astype(dtype, copy=False), np.broadcast_to(hh.astype(dtype), (n,)).copy(), k


def _real_array(name: str, value) -> np.ndarray:
    if isinstance(value, (str, bytes)) or value is None:
        expected(name, "a real array", value)
    try:
        a = np.asarray(value)
    except (TypeError, ValueError):
        expected(name, "a real array (not ragged)", value)
    if a.dtype.kind == "c":
        raise ValidationError(f"{name}: complex values are not accepted (dtype {a.dtype}); valid: real numbers")
    if a.dtype.kind not in "iuf":
        raise ValidationError(f"{name}: expected real numbers, got dtype {a.dtype}")
    return a


def parse_points(text: str, dim: int | None = None, name: str = "probes") -> tuple[tuple[float, ...], ...]:
    """``"x,y; x,y"`` (2D) or ``"x,y,z; ..."`` (3D) -> tuple of points; '' -> ().

    Raises ValueError naming the option, the entry and the expected form."""
    points = []
    for k, entry in enumerate(e for e in str(text).split(";") if e.strip()):
        try:
            xs = tuple(float(v) for v in entry.split(","))
        except ValueError:
            raise ValidationError(f"{name}: cannot read point {k + 1} {entry.strip()!r}; valid: 'x,y;x,y' (2D) or "
                             "'x,y,z;...' (3D), coordinates in m") from None
        if not all(math.isfinite(v) for v in xs) or len(xs) not in (2, 3) or (dim and len(xs) != dim):
            want = f"{dim} finite coordinates" if dim else "2 or 3 finite coordinates"
            raise ValidationError(f"{name}: point {k + 1} {entry.strip()!r} is out of range; valid: {want} per point, "
                             "points separated by ';'")
        points.append(xs)
    if len({len(p) for p in points}) > 1:
        raise ValidationError(f"{name}: every point needs the same number of coordinates (2D: x,y; 3D: x,y,z)")
    return tuple(points)
