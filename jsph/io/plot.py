"""Pictures of a run: snapshot PNG, diagnostics time series, animation (host side).

Every figure is a ``matplotlib.figure.Figure`` object, never a pyplot figure, and the global
backend is never switched: in Jupyter, ``plt.plot`` cells after a run still show their plots, and
the Figures returned display inline (as PNG) when they are a cell's last expression.

    snapshot(h5, png, field="pressure", index=-1)     -> png path
    particles_figure(h5, field=..., index=...)          -> Figure
    diagnostics_figure(h5, reference=None)              -> Figure (energies, mass, scene series)
    animate(h5, "run.gif", field="velocity")           -> path (GIF via Pillow; .mp4 needs ffmpeg)
"""

from __future__ import annotations

import os
import shutil

import numpy as np

from .hdf5 import open_h5

#: kind index -> label (state.FLUID, WALL, BODY)
KIND_LABELS = {0: "fluid", 1: "walls", 2: "bodies"}


def _figure(size=(7, 5), dpi=110):
    from matplotlib.figure import Figure

    class JsphFigure(Figure):
        """A plain Figure that also displays itself in Jupyter (PNG) without pyplot or a backend."""

        def _repr_png_(self):
            import io

            buf = io.BytesIO()
            self.savefig(buf, format="png")
            return buf.getvalue()

    return JsphFigure(figsize=size, dpi=dpi)


def _field_values(frame_field: np.ndarray) -> np.ndarray:
    """A scalar per particle: vectors are shown by their magnitude."""
    a = np.asarray(frame_field)
    return np.linalg.norm(a, axis=1) if a.ndim == 2 else a


def _read_particles(h5_path: str, field: str, index: int):
    with open_h5(h5_path) as f:
        n = int(f["time"].shape[0])
        if n == 0:
            raise ValueError(f"plot: {h5_path!r} holds no frame yet")
        i = index + n if index < 0 else index
        if not 0 <= i < n:
            raise ValueError(f"index: frame {index} out of range; {h5_path!r} has {n} frames")
        if field not in f["particles"]:
            raise ValueError(f"field: {field!r} not in {h5_path!r}; valid: {', '.join(sorted(f['particles']))}")
        return (f["particles/position"][i], f["particles/kind"][i], _field_values(f["particles"][field][i]),
                float(f["time"][i]), str(f.attrs.get("scene", "")))


def _draw_particles(ax, x, kind, val, *, field, t, title, norm=None):
    fluid = kind == 0
    ax_y = 1 if x.shape[1] == 2 else 2
    for k, colour in ((1, "0.6"), (2, "tab:red")):
        sel = kind == k
        if sel.any():
            ax.scatter(x[sel, 0], x[sel, ax_y], s=1, c=colour, lw=0, label=KIND_LABELS[k])
    size = max(0.5, 6000.0 / max(int(fluid.sum()), 1))
    sc = ax.scatter(x[fluid, 0], x[fluid, ax_y], s=size, c=val[fluid], cmap="viridis", lw=0, norm=norm)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]" if ax_y == 1 else "z [m] (x-z projection)")
    ax.set_title(f"{title}  t = {t:.4g} s")
    return sc


def particles_figure(h5_path: str, *, field: str = "pressure", index: int = -1, title: str | None = None):
    """Scatter plot of one frame coloured by ``field`` (vectors: magnitude; 3D: x-z projection)."""
    x, kind, val, t, scene = _read_particles(h5_path, field, index)
    fig = _figure()
    ax = fig.add_subplot()
    sc = _draw_particles(ax, x, kind, val, field=field, t=t, title=scene if title is None else title)
    fig.colorbar(sc, ax=ax, label=field)
    fig.tight_layout()
    return fig


def snapshot(h5_path: str, png_path: str, *, title: str = "", field: str = "pressure", index: int = -1):
    """PNG of one frame (see ``particles_figure``); returns ``png_path``."""
    fig = particles_figure(h5_path, field=field, index=index, title=title or None)
    fig.savefig(png_path)
    return png_path


def diagnostics_figure(h5_path: str, *, reference: dict | None = None):
    """Time series of a run: kinetic energy, total mass (relative change) and each scene series.

    A series ``X`` with a companion ``X_exact`` is drawn against it; ``reference`` adds measured
    data: ``{"front_Z_over_a": {"x": "T", "x_ref": [...], "y_ref": [...], "label": "..."}}``
    (``x`` names the diagnostic used as abscissa; default time)."""
    from .hdf5 import read_diagnostics

    d = read_diagnostics(h5_path)
    t = d.pop("time")
    reference = reference or {}
    scene = [k for k in d if k not in ("kinetic_energy", "total_mass") and not k.endswith("_exact")
             and k not in {r.get("x") for r in reference.values()} and k != "T"]
    n_panels = 2 + len(scene)
    cols = 2 if n_panels > 1 else 1
    rows = int(np.ceil(n_panels / cols))
    fig = _figure(size=(5.5 * cols, 3.0 * rows))
    axes = [fig.add_subplot(rows, cols, i + 1) for i in range(n_panels)]
    axes[0].plot(t, d["kinetic_energy"], color="tab:blue")
    axes[0].set_title("kinetic energy (fluid) [J]")
    m = np.asarray(d["total_mass"], np.float64)
    axes[1].plot(t, (m - m[0]) / m[0] if m[0] else m, color="tab:green")
    axes[1].set_title("total mass: relative change")
    for ax, k in zip(axes[2:], scene):
        ref = reference.get(k)
        xk = ref.get("x") if ref else None
        xs = d[xk] if xk and xk in d else t
        ax.plot(xs, np.asarray(d[k]).reshape(len(xs), -1), label="jsph")  # array series: one line per entry
        if k + "_exact" in d:
            ax.plot(xs, d[k + "_exact"], "k--", label="exact")
        if ref:  # the measured points over the simulated range (plus a margin)
            xr, yr = np.asarray(ref["x_ref"], float), np.asarray(ref["y_ref"], float)
            keep = xr <= np.nanmax(xs) * 1.15 if len(xs) and np.nanmax(xs) > 0 else np.ones(len(xr), bool)
            ax.plot(xr[keep], yr[keep], "o", ms=3, color="tab:red", label=ref.get("label", "reference"))
        if ref or k + "_exact" in d:
            ax.legend(fontsize=8)
        ax.set_title(k)
        ax.set_xlabel(xk if xk and xk in d else "t [s]")
    for ax in axes[:2]:
        ax.set_xlabel("t [s]")
    with open_h5(h5_path) as f:
        fig.suptitle(f"{f.attrs.get('scene', '')}: {len(t)} frames to t = {t[-1]:.4g} s")
    fig.tight_layout()
    return fig


def animate(h5_path: str, out_path: str, *, field: str = "velocity", fps: int = 10, stride: int = 1,
            dpi: int = 80) -> str:
    """Animation of the particles coloured by ``field`` with a fixed colour scale.

    ``out_path`` ending in .gif uses Pillow (always available with matplotlib); .mp4 needs ffmpeg
    on the PATH (a clear error otherwise). ``stride`` keeps every stride-th frame."""
    from matplotlib.animation import FFMpegWriter, PillowWriter
    from matplotlib.colors import Normalize

    ext = os.path.splitext(out_path)[1].lower()
    if ext not in (".gif", ".mp4"):
        raise ValueError(f"animate: output must end in .gif or .mp4, got {out_path!r}")
    if ext == ".mp4" and shutil.which("ffmpeg") is None:
        raise ValueError("animate: .mp4 needs ffmpeg on the PATH (not found); write a .gif instead")
    if stride < 1 or fps < 1:
        raise ValueError(f"animate: stride and fps must be >= 1, got stride={stride}, fps={fps}")
    with open_h5(h5_path) as f:
        n = int(f["time"].shape[0])
        if field not in f["particles"]:
            raise ValueError(f"field: {field!r} not in {h5_path!r}; valid: {', '.join(sorted(f['particles']))}")
        frames = list(range(0, n, stride))
        kind0 = f["particles/kind"][0]
        vals = [_field_values(f["particles"][field][i])[kind0 == 0] for i in frames]
        pos = [f["particles/position"][i] for i in frames]
        scene = str(f.attrs.get("scene", ""))
    ax_y = 1 if pos[0].shape[1] == 2 else 2
    lim_lo = np.min([p.min(axis=0) for p in pos], axis=0)
    lim_hi = np.max([p.max(axis=0) for p in pos], axis=0)
    pad = 0.02 * float(np.max(lim_hi - lim_lo))
    lo = min(float(np.min(v)) for v in vals)
    hi = max(float(np.max(v)) for v in vals)
    norm = Normalize(lo, hi if hi > lo else lo + 1.0)
    fig = _figure(size=(7, 5), dpi=dpi)
    writer = PillowWriter(fps=fps) if ext == ".gif" else FFMpegWriter(fps=fps)
    with writer.saving(fig, out_path, dpi):
        for k, i in enumerate(frames):
            x, kind, val, t, _ = _read_particles(h5_path, field, i)
            fig.clear()
            ax = fig.add_subplot()
            sc = _draw_particles(ax, x, kind, val, field=field, t=t, title=scene, norm=norm)
            ax.set_xlim(lim_lo[0] - pad, lim_hi[0] + pad)
            ax.set_ylim(lim_lo[ax_y] - pad, lim_hi[ax_y] + pad)
            fig.colorbar(sc, ax=ax, label=field)
            fig.tight_layout()
            writer.grab_frame()
    return out_path
