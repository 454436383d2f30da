"""``jsph export | plot | animate FILE.h5``: the commands that only read a run's files (see ``jsph/cli.py``)."""

from __future__ import annotations

import os


def add_parsers(sub):
    e = sub.add_parser("export", help="export a run for other tools (VTU series + .pvd; XDMF index)")
    e.add_argument("file", metavar="FILE.h5")
    e.add_argument("--vtk", action="store_true", help="VTU file per frame + .pvd (default if nothing else is asked)")
    e.add_argument("--xdmf", action="store_true", help="(re)write FILE.xdmf beside FILE.h5")
    e.add_argument("--out", default=None, help="folder of the VTU files (default: beside FILE.h5, SCENE_vtk/)")
    e.add_argument("--stride", type=int, default=1, help="every N-th frame (default 1)")
    p = sub.add_parser("plot", help="diagnostics time series of a run (PNG)")
    p.add_argument("file", metavar="FILE.h5")
    p.add_argument("--out", default=None, help="PNG path (default: FILE_diagnostics.png)")
    p.add_argument("--field", default=None, help="also write a snapshot coloured by this field (FILE_FIELD.png)")
    p.add_argument("--frame", type=int, default=-1, help="frame of the snapshot (default: last)")
    a = sub.add_parser("animate", help="animation of the particles (GIF, or MP4 with ffmpeg)")
    a.add_argument("file", metavar="FILE.h5")
    a.add_argument("--out", default=None, help="output .gif or .mp4 (default: FILE.gif)")
    a.add_argument("--field", default="velocity", help="colour field (default velocity; vectors: magnitude)")
    a.add_argument("--fps", type=int, default=10)
    a.add_argument("--stride", type=int, default=1, help="every N-th frame (default 1)")


def run_command(args, *, reference=None) -> int:
    """Run ``export``, ``plot`` or ``animate``; ``reference(h5) -> dict`` gives measured curves for plot."""
    if not os.path.isfile(args.file):
        raise ValueError(f"file: {args.file!r} not found")
    return {"export": _export, "plot": _plot, "animate": _animate}[args.cmd](args, reference)


def _export(args, reference) -> int:
    from .xdmf import write_xdmf

    if args.xdmf:
        print(f"xdmf: {write_xdmf(args.file)}")
    if args.vtk or not args.xdmf:
        from .vtk import export_vtk

        print(f"vtk: {export_vtk(args.file, args.out, stride=args.stride)}")
    return 0


def _plot(args, reference) -> int:
    from .plot import diagnostics_figure, snapshot

    root = os.path.splitext(args.file)[0]
    out = args.out or root + "_diagnostics.png"
    diagnostics_figure(args.file, reference=reference(args.file) if reference else None).savefig(out)
    print(f"diagnostics: {out}")
    if args.field:
        print(f"snapshot: {snapshot(args.file, f'{root}_{args.field}.png', field=args.field, index=args.frame)}")
    return 0


def _animate(args, reference) -> int:
    from .plot import animate

    out = args.out or os.path.splitext(args.file)[0] + ".gif"
    print(f"animation: {animate(args.file, out, field=args.field, fps=args.fps, stride=args.stride)}")
    return 0
