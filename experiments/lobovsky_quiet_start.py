"""Does a quiet start of the dam-break column change Lobovsky's P1 record? (issue 12, items 3-4; an experiment.)

The column of ``validate_lobovsky.py`` (2H x H, H = 0.3 m) is relaxed onto the scheme's discrete balance behind
a gate before the release: ``jsph.settle(scene, like=gated)``, ``gated`` the same scene with a three-particle
wall ('obstacle') standing at the column's face x = a up to 0.75 a (so the fluid rows are the same), then run
from that state at rest, and compared with the default start (the laid-out hydrostatic Tait state) at each
resolution: P1's first impact peak raw and smoothed (centred moving average over 0.05 in t sqrt(g/H)), its time
and the lowest pressure after it (tension), in rho g H. Prints one line per run (no table is written: the
figures are quoted in docs/validation.md, Lobovsky section).

    taskset -c 1 python experiments/lobovsky_quiet_start.py 20 40     # H/20 and H/40, ~10 min on one core
"""

from __future__ import annotations

import os
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import validate_lobovsky as VL  # noqa: E402
from validate_lib import run  # noqa: E402


def main(argv=None) -> int:
    import jsph
    from jsph.io.hdf5 import read_probes
    from jsph.reference import read

    levels = [int(a) for a in (sys.argv[1:] if argv is None else argv)] or [20, 40]
    ref = read(VL.REF)
    exp = VL._figures(ref["t_sqrt_g_over_H"], ref["p_over_rho_g_H"])
    print(f"experiment: peak {exp['peak']:.2f} at {exp['t_peak']:.2f}, min after {exp['min_after']:.2f}")
    for n_h in levels:
        scene, _ = VL._scene(n_h)
        dx = VL.H / n_h
        keep = {k: scene.options[k] for k in ("a", "height", "tank_length", "tank_height", "dx", "probes", "scheme",
                                             "probe_dt", "t_end")}
        gated = jsph.make_scene("dam_break", obstacle=f"1.0,0.0,{1.0 + 3 * dx / VL.A},0.75", **keep)
        c0 = time.process_time()
        quiet = jsph.settle(scene, like=gated)
        print(f"H/{n_h}: relaxation {time.process_time() - c0:.0f} s CPU (compilation included)", flush=True)
        for label, sc in (("default start", scene), ("quiet start", quiet)):
            s = run(sc, "lobovsky_quiet", f"H{n_h}_{label.split()[0]}")
            pr = read_probes(s.h5_path)
            t, p = pr["time"] * VL.T_SCALE, pr["pressure"][:, 0] / (VL.RHO * VL.G * VL.H)
            raw, sm = VL._figures(t, p), VL._figures(t, VL._smooth(t, p, 0.05))
            print(f"H/{n_h} {label}: P1 peak raw {raw['peak']:.2f} ({(raw['peak'] / exp['peak'] - 1) * 100:+.0f} %), "
                  f"smoothed {sm['peak']:.2f} ({(sm['peak'] / exp['peak'] - 1) * 100:+.0f} %) at {raw['t_peak']:.2f}; "
                  f"min after raw {raw['min_after']:.2f}, smoothed {sm['min_after']:.2f}", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
