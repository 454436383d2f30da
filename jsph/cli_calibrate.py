"""``jsph calibrate SCENE --param h_ratio [--param ...] --target analytic|FILE`` (see ``jsph/cli.py``)."""

from __future__ import annotations

import math
import os

from .checks import ValidationError


def add_parser(sub):
    c = sub.add_parser("calibrate", help="fit parameters of a scene to a target by gradient descent through the run")
    c.add_argument("scene")
    c.add_argument("--param", action="append", required=True, metavar="NAME",
                   help="parameter to fit (repeatable): h_ratio, alpha, c0, viscosity, ...")
    c.add_argument("--target", default="analytic",
                   help="analytic (the scene's analytic solution), a CSV time series (path, or a path inside "
                        "../shared/reference; FILE:column picks a column) or an .h5 run (its kinetic energy)")
    c.add_argument("--iterations", type=int, default=30, help="optimiser iterations (default 30)")
    c.add_argument("--lr", type=float, default=0.2, help="Adam learning rate on the unconstrained scale (default 0.2)")
    c.add_argument("--bounds", action="append", default=[], metavar="NAME=LO:HI",
                   help="valid range of a fitted parameter (default: h_ratio 0.9:2.0, alpha 0:2, ...)")
    c.add_argument("--init", action="append", default=[], metavar="NAME=VALUE", help="start value (default: the scene's)")
    c.add_argument("--n-steps", type=int, default=None, help="rollout length in steps (default: t_end / dt)")
    c.add_argument("--checkpoint-every", type=_checkpoint_every, default="auto", metavar="K",
                   help="checkpoint the rollout every K steps, or 'auto' (default: segments of ~sqrt(n) steps, "
                   "every step rematerialised; bounds gradient memory for long runs)")
    c.add_argument("--dx", type=float, default=None, help="particle spacing")
    c.add_argument("--t-end", type=float, default=None, help="end time of the rollout")
    c.add_argument("--dtype", default=None, help="float32 (default) or float64")
    c.add_argument("--nnps", default=None, help="neighbour search method")
    c.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="scene option (repeatable)")
    c.add_argument("--out", default="results", help="directory for calib_SCENE.json/.csv/.png (default: results)")
    c.add_argument("--no-progress", action="store_true")
    c.add_argument("--max-memory", default=None, metavar="SIZE",
                   help="memory the calibration may use (e.g. 64G; default: MemAvailable; = JSPH_MAX_MEMORY)")
    c.add_argument("--fast-compile", action="store_true",
                   help="compile without XLA optimisation (starts ~3x sooner, steps run slower; for short runs)")
    return c


def _pairs(items, flag, parse):
    out = {}
    for item in items:
        if "=" not in item:
            raise ValueError(f"{flag}: expected NAME=VALUE, got {item!r}")
        k, v = item.split("=", 1)
        try:
            out[k.strip()] = parse(v.strip())
        except ValidationError as e:  # readable but out of range (e.g. lo > hi): say so
            raise ValidationError(f"{flag} {k.strip()}: {e}") from None
        except ValueError:
            raise ValueError(f"{flag} {k.strip()}: cannot read {v.strip()!r}") from None
    return out


def _checkpoint_every(text):
    """--checkpoint-every: 'auto' or an integer >= 1 (argparse type)."""
    import argparse

    if text.strip().lower() == "auto":
        return "auto"
    try:
        k = int(text)
    except ValueError:
        k = 0
    if k < 1:
        raise argparse.ArgumentTypeError(f"{text!r} is not valid; valid: 'auto' or an integer K >= 1")
    return k


def _interval(text):
    lo, hi = text.split(":")
    lo, hi = float(lo), (math.inf if hi.strip().lower() in ("", "inf") else float(hi))
    if not lo < hi:
        raise ValidationError(f"{text!r}: lo = {lo:g} is not below hi = {hi:g}; valid: LO:HI with LO < HI")
    return lo, hi


def run(args, parser, options_from) -> int:
    """Run the calibrate subcommand; returns the exit status (errors propagate as ValueError)."""
    import argparse

    from .scenes import make_scene, scene_module

    scene_module(args.scene)
    if args.iterations < 1:
        raise ValueError(f"--iterations: must be >= 1, got {args.iterations}")
    if not (args.lr > 0 and math.isfinite(args.lr)):
        raise ValueError(f"--lr: must be > 0, got {args.lr}")
    if args.n_steps is not None and args.n_steps < 1:
        raise ValueError(f"--n-steps: must be >= 1, got {args.n_steps}")
    if os.path.exists(args.out) and not os.path.isdir(args.out):
        raise ValueError(f"--out: {args.out!r} exists and is not a directory")
    bounds = _pairs(args.bounds, "--bounds", _interval)
    init = _pairs(args.init, "--init", float)
    # scene options exactly as `jsph run` reads them (its defaults for anything calibrate does not set)
    base = parser.parse_args(["run", args.scene])
    ns = argparse.Namespace(**{**vars(base), **{k: v for k, v in vars(args).items() if k in vars(base)}})
    scene = make_scene(args.scene, **options_from(ns))
    from .calibration import calibrate

    try:
        res = calibrate(scene, list(dict.fromkeys(args.param)), args.target, n_steps=args.n_steps,
                        iterations=args.iterations, learning_rate=args.lr, bounds=bounds or None,
                        init=init or None, checkpoint_every=args.checkpoint_every, out=args.out,
                        progress=not args.no_progress,
                        compiler_options={"xla_backend_optimization_level": 0} if args.fast_compile else None)
    except RuntimeError as e:  # the very first rollout failed: a problem of the inputs
        raise ValueError(str(e)) from None
    print("\n".join(res.lines()))
    return 1 if res.stopped else 0
