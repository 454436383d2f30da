"""Twin calibration of a rigid body's mass from its velocity trace (wedge_drop, issue 11).

    python experiments/calibrate_body_mass.py            # dx = 0.05 m, 10 ms, float32, adaptive step (~2 min)
    python experiments/calibrate_body_mass.py --dx 0.03  # finer

1. The "measurement": ``jsph.simulate`` of wedge_drop with its 94 kg (frames every ~1 ms).
2. ``jsph.calibrate(scene(mass=M0), "body_mass", BodySeriesTarget.from_run(h5, "body_velocity"))`` from
   M0 = 130 kg and from M0 = 60 kg (Adam, 15 iterations, the default relative range [M0/4, 4 M0]).
Writes docs/tables/calib_wedge_mass.md and docs/figures/calib_wedge_mass.png (loss and mass per iteration).
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time

import validate_lib as vl


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--dx", type=float, default=0.05)
    ap.add_argument("--t-end", type=float, default=0.01)
    ap.add_argument("--iterations", type=int, default=15)
    args = ap.parse_args(argv)

    import jsph
    from jsph.calibration import BodySeriesTarget

    work = tempfile.mkdtemp(prefix="calib_mass_")
    truth = jsph.make_scene("wedge_drop", dx=args.dx, t_end=args.t_end)
    jsph.simulate(truth, out=os.path.join(work, "truth"), progress=False, n_frames=10, png=False)
    h5 = os.path.join(work, "truth", "wedge_drop.h5")
    rows, curves = [], []
    for m0 in (130.0, 60.0):
        target = BodySeriesTarget.from_run(h5, "body_velocity")
        t0 = time.perf_counter()
        res = jsph.calibrate(jsph.make_scene("wedge_drop", dx=args.dx, t_end=args.t_end, mass=m0), "body_mass",
                             target, iterations=args.iterations, progress=False)
        wall = time.perf_counter() - t0
        m = res.values["body_mass"][0]
        rows.append([f"{m0:g}", vl.fmt(m, 5), f"{100 * (m / 94.0 - 1):+.3f}", f"{res.history[0]['loss']:.3g}",
                     f"{res.loss:.3g}", str(len(res.history)), f"{wall:.0f}"])
        curves.append((m0, [r["iteration"] for r in res.history], [r["loss"] for r in res.history],
                       [r["params"]["body_mass"][0] for r in res.history]))
        print(f"start {m0} kg -> {m:.4f} kg ({100 * (m / 94 - 1):+.3f} %), loss {res.loss:.3g}, {wall:.0f} s",
              flush=True)
    text = (f"Twin experiment: wedge_drop at dx = {args.dx} m, t_end = {args.t_end} s, float32, adaptive step; "
            f"target = the vertical and horizontal body velocity in the frames of a 94 kg run "
            f"(`BodySeriesTarget.from_run`).\n\n"
            + vl.md_table(["start mass [kg]", "fitted [kg]", "error [%]", "loss at start", "best loss",
                           "evaluations", "wall s (incl. compile)"], rows))
    vl.write_table("calib_wedge_mass", text, "python experiments/calibrate_body_mass.py "
                   + " ".join(sys.argv[1:] if argv is None else argv))
    plt = vl.pyplot()
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(9, 3.4))
    for m0, it, loss, mass in curves:
        a1.semilogy(it, loss, "o-", ms=3, label=f"from {m0:g} kg")
        a2.plot(it, mass, "o-", ms=3, label=f"from {m0:g} kg")
    a2.axhline(94.0, color="k", lw=0.8, ls="--", label="true 94 kg")
    a1.set(xlabel="iteration", ylabel="loss (relative L2 of the velocity)^2")
    a2.set(xlabel="iteration", ylabel="body_mass [kg]")
    a1.legend(), a2.legend()
    fig.tight_layout()
    fig.savefig(vl.figure_path("calib_wedge_mass"), dpi=120)
    print("wrote", vl.figure_path("calib_wedge_mass"))
    return 0


if __name__ == "__main__":
    sys.exit(main())
