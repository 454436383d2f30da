"""Command line: ``jsph scenes``, ``jsph run SCENE [options]`` and ``jsph calibrate SCENE --param NAME ...``.

Bad input (unknown scene, bad option, unwritable output, ...) prints one line naming the
parameter and its valid range to stderr and exits with status 2, without a traceback.
"""

from __future__ import annotations

import argparse
import sys


def _parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="jsph", description="Differentiable SPH in JAX")
    sub = ap.add_subparsers(dest="cmd", required=True)
    sub.add_parser("scenes", help="list the scenes")
    r = sub.add_parser("run", help="run a scene, write DIR/SCENE.h5 and a PNG")
    r.add_argument("scene")
    r.add_argument("--dx", type=float, default=None, help="particle spacing")
    r.add_argument("--t-end", type=float, default=None, help="end time")
    r.add_argument("--out", default="results", help="output directory (default: results)")
    r.add_argument("--dtype", default=None, help="float32 (default) or float64")
    r.add_argument("--nnps", default=None, help="neighbour search: " + "all_pairs | linked_list | "
                   "improved_linked_list | adt")
    r.add_argument("--frames", type=int, default=50, help="output frames (default 50)")
    r.add_argument("--graded", type=float, default=None, metavar="RATIO",
                   help="particle diffusion model, dx_max/dx_min = RATIO (1 = uniform; = --set graded=RATIO)")
    r.add_argument("--h-mode", default=None, help="smoothing length: constant | fixed | adaptive (= --set h_mode=...)")
    r.add_argument("--h-average", default=None, help="pair average of h: mean | kernel (= --set h_average=...)")
    r.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="scene option (repeatable)")
    r.add_argument("--no-progress", action="store_true")
    r.add_argument("--resume", action="store_true", help="continue from the last frame of DIR/SCENE.h5")
    o = sub.add_parser("options", help="list a scene's options")
    o.add_argument("scene")
    from .calibration._cli import add_parser as _add_calibrate_parser

    _add_calibrate_parser(sub)
    return ap


class UsageError(ValueError):
    pass


def _options_from(args) -> dict:
    opts = {}
    for item in args.set:
        if "=" not in item:
            raise UsageError(f"--set: expected KEY=VALUE, got {item!r}")
        k, v = item.split("=", 1)
        opts[k.strip()] = v.strip()
    if args.dx is not None:
        if not args.dx > 0:
            raise UsageError(f"--dx: must be > 0, got {args.dx}")
        opts["dx"] = args.dx
    if args.t_end is not None:
        if not args.t_end > 0:
            raise UsageError(f"--t-end: must be > 0, got {args.t_end}")
        opts["t_end"] = args.t_end
    if args.dtype is not None:
        if args.dtype not in ("float32", "float64"):
            raise UsageError(f"--dtype: must be float32 or float64, got {args.dtype!r}")
        opts["dtype"] = args.dtype
    if args.nnps is not None:
        opts["nnps"] = args.nnps
    # shortcuts for scene options (validated by the scene's Option, like --set)
    for key, value in (("graded", args.graded), ("h_mode", args.h_mode), ("h_average", args.h_average)):
        if value is not None:
            opts[key] = value
    if args.frames < 1:
        raise UsageError(f"--frames: must be >= 1, got {args.frames}")
    return opts


def main(argv=None) -> int:
    args = _parser().parse_args(argv)
    try:
        if args.cmd == "scenes":
            from .scenes import SCENES, scene_module

            for name in SCENES:
                print(f"{name:14s} {scene_module(name).DESCRIPTION}")
            return 0
        if args.cmd == "options":
            from .scenes import scene_options

            for k, o in scene_options(args.scene).items():
                print(f"{k:20s} {o.type.__name__:6s} default {o.default!r:12s} {o.help}")
            return 0
        if args.cmd == "calibrate":
            from .calibration._cli import run as _run_calibrate

            return _run_calibrate(args, _parser(), _options_from)
        import os

        from .scenes import make_scene, scene_module

        scene_module(args.scene)  # unknown scene -> clear error before anything heavy
        if os.path.exists(args.out) and not os.path.isdir(args.out):
            raise UsageError(f"--out: {args.out!r} exists and is not a directory")
        try:
            os.makedirs(args.out, exist_ok=True)
        except OSError as e:
            raise UsageError(f"--out: cannot create {args.out!r} ({e.strerror})") from None
        if not os.access(args.out, os.W_OK):
            raise UsageError(f"--out: directory {args.out!r} is not writable")
        scene = make_scene(args.scene, **_options_from(args))
        from .run.driver import simulate

        summary = simulate(scene, out=args.out, n_frames=args.frames, progress=not args.no_progress,
                           resume=args.resume)
        print("\n".join(summary.lines()))
        return 1 if summary.stopped else 0
    except (ValueError, FileNotFoundError) as e:
        print(f"jsph: error: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
