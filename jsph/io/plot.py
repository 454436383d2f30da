"""PNG snapshots of a run (matplotlib, Agg backend; host side)."""

from __future__ import annotations

import h5py
import numpy as np


def snapshot(h5_path: str, png_path: str, *, title: str = "", field: str = "pressure", index: int = -1):
    """Scatter plot of the last frame coloured by ``field`` (2D; 3D shows an x-z projection)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    with h5py.File(h5_path, "r") as f:
        x = f["particles/position"][index]
        kind = f["particles/kind"][index]
        val = f["particles"][field][index]
        t = float(f["time"][index])
    fluid = kind == 0
    ax_y = 1 if x.shape[1] == 2 else 2
    fig, ax = plt.subplots(figsize=(7, 5), dpi=110)
    ax.scatter(x[~fluid, 0], x[~fluid, ax_y], s=1, c="0.6", lw=0)
    size = max(0.5, 6000.0 / max(int(fluid.sum()), 1))
    sc = ax.scatter(x[fluid, 0], x[fluid, ax_y], s=size, c=val[fluid], cmap="viridis", lw=0)
    fig.colorbar(sc, ax=ax, label=field)
    ax.set_aspect("equal")
    ax.set_xlabel("x")
    ax.set_ylabel("y" if ax_y == 1 else "z")
    ax.set_title(f"{title}  t = {t:.4g}")
    fig.tight_layout()
    fig.savefig(png_path)
    plt.close(fig)
    return png_path
