"""The rising-bubble boxes with one fluid at rest (issue 10: where the 3D graded models failed): spurious
velocities, uniform against graded, per option of the walls' push and the pair volume weights.

    python experiments/quiet_box.py [--t2 0.5] [--t3 0.2]

hysing_tc1 (2D, r0/dx = 10) and bubble_3d (3D, r0/dx = 5) with the bubble given the liquid's density, sound
speed and viscosity and sigma = 0: a closed box of one fluid in hydrostatic balance, whose exact solution is
rest. The largest fluid speed over the run (over its 20 output frames), and the 99th percentile / largest
speed in the last frame, are the spurious currents of the discretisation (walls, corners, the graded fill's spacing transitions): for the
uniform model, the graded one (ratio 3, variable h) with the default pair volumes (2 V_i V_j) and with Hu &
Adams's (V_i^2 + V_j^2), and with the side walls' full push. Writes docs/tables/validation_quiet_box.md; the
numbers before session 20 (coarse-fluid-next-to-fine-wall 3D graded walls, the side walls' whole tangential
force dropped) are quoted in docs/multiphase.md (measured at commit daabdc5 with the same runs).
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from validate_lib import md_table, write_table

ONE_FLUID = {"rho_light": 1000.0, "c0_light": 14.0, "mu_light": 10.0, "sigma": 0.0}
CASES = [("uniform", {}), ("uniform, side_push=full", {"side_push": "full"}),
         ("graded 3", {"graded": 3.0}), ("graded 3, volumes=squares", {"graded": 3.0, "volumes": "squares"}),
         ("graded 3, side_push=full", {"graded": 3.0, "side_push": "full"})]


def speeds(scene_name: str, dx: float, t_end: float, opts: dict) -> list:
    import h5py

    import jsph

    scene = jsph.make_scene(scene_name, dx=dx, t_end=t_end, **ONE_FLUID, **opts)
    with tempfile.TemporaryDirectory() as out:
        s = jsph.simulate(scene, out=out, progress=False, png=False, n_frames=20)
        with h5py.File(s.h5_path) as f:
            fluid = f["/particles/kind"][0] == 0
            v = np.linalg.norm(f["/particles/velocity"][:, fluid], axis=-1)
    peak = float(v.max())
    return [scene.scheme.n_fluid, peak, float(v[-1].max()), float(np.percentile(v[-1], 99)),
            str(s.stopped) if s.stopped else "-"]


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--t2", type=float, default=0.5, help="2D end time [s]")
    ap.add_argument("--t3", type=float, default=0.2, help="3D end time [s]")
    a = ap.parse_args(argv)
    rows = []
    for scene_name, dx, t_end in (("hysing_tc1", 0.025, a.t2), ("bubble_3d", 0.05, a.t3)):
        for label, opts in CASES:
            r = speeds(scene_name, dx, t_end, opts)
            print(scene_name, label, r, flush=True)
            rows.append([scene_name, label, t_end, *r])
    table = md_table(["scene", "model", "t_end s", "fluid", "max |v| over the run m/s", "max |v| at t_end",
                      "99th pct |v| at t_end", "stopped"], rows)
    text = ("One fluid at rest in the rising-bubble boxes (the bubble with the liquid's density, c0 and viscosity, "
            "sigma = 0; hydrostatic start; exact solution: rest). For scale: TC1's bubble rises at ~0.24 m/s.\n\n"
            + table)
    cmd = "python experiments/quiet_box.py" + (f" --t2 {a.t2:g}" if a.t2 != 0.5 else "") + \
        (f" --t3 {a.t3:g}" if a.t3 != 0.2 else "")
    write_table("quiet_box", text, cmd)
    print("wrote docs/tables/validation_quiet_box.md")


if __name__ == "__main__":
    main()
