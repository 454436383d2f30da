"""Picture of a scene's initial particles, coloured by spacing (fluid: discs, walls: squares).

    python docs/examples/plot_initial.py docs/examples/custom_scene.py docs/figures/custom_scene_initial.png
    python docs/examples/plot_initial.py dam_break out.png --set graded=3

Any name ``jsph.make_scene`` accepts (built-in, registered, a .py file); ``--set KEY=VALUE`` options.
"""

from __future__ import annotations

import sys

import numpy as np


def main(argv):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    import jsph

    name, out = argv[0], argv[1]
    opts = dict(a.split("=", 1) for a in argv[3::2]) if len(argv) > 2 else {}
    scene = jsph.make_scene(name, **opts)
    p = scene.particles
    x, s, kind = np.asarray(p.position), np.asarray(p.spacing), np.asarray(p.kind)
    fig, ax = plt.subplots(figsize=(9, 4.8))
    norm = matplotlib.colors.Normalize(s.min(), s.max())
    for k, marker, label in ((jsph.FLUID, "o", "fluid"), (jsph.WALL, "s", "walls / obstacle")):
        sel = kind == k
        # marker area ~ the particle's own area on screen (points^2 scale with spacing^2)
        size = (s[sel] / s.min()) ** 2 * 4.0
        sc = ax.scatter(x[sel, 0], x[sel, 1], c=s[sel], s=size, marker=marker, cmap="viridis", norm=norm,
                        linewidths=0, label=f"{label} ({sel.sum()})")
    fig.colorbar(sc, ax=ax, label="particle spacing [m]")
    ax.set_aspect("equal")
    ax.set_title(f"{scene.name}: {scene.n_particles} particles, graded = {scene.options['graded']:g} "
                 f"(reached {scene.options['graded_reached']:g}), dx = {scene.options['dx']:.4g} m")
    ax.legend(loc="upper right", fontsize=8)
    fig.tight_layout()
    fig.savefig(out, dpi=130)
    print(f"{out}: {scene.n_particles} particles")


if __name__ == "__main__":
    main(sys.argv[1:])
