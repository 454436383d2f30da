"""2D dam break: surge front Z/a against Martin & Moyce (1952), T = t sqrt(2 g / a) <= 3.

    python experiments/validate_dam_break.py              # dx = a/15, a/25, a/40 (~6-12 min on 2 cores)
    python experiments/validate_dam_break.py --quick      # dx = a/10, a/15
    python experiments/validate_dam_break.py --reuse      # table + figure from the last runs' files
    python experiments/validate_dam_break.py --fixed-dt   # the fixed reference dt (time_step="fixed")

Scene defaults (``jsph/scenes/dam_break.py``): column a x 2a, a = 2.25 in = 0.05715 m, tank 5a,
c0 = 10 sqrt(2 g 2a), alpha = 0.02, delta-SPH 0.1, no-slip Adami walls, hydrostatic start.
Two digitisations of M&M's Fig. 3 (n^2 = 2, a = 2.25 in), ``../shared/reference/03_dam_break/``:
  * primary: ``martin_moyce_1952_surge_front_a2.25in_n2_2.csv`` (PySPH, T = t sqrt(2g/a));
  * alt: ``martin_moyce_1952_surge_front_alt_digitisation_tsqrtg_over_a.csv`` (jax-sph/TrixiParticles,
    t sqrt(g/a), converted with T = sqrt(2) t').
The a = 1.125 in series (``..._a1.125in_n2_2.csv``) is plotted for the experimental scatter
between column sizes. Errors: (Z_SPH - Z_exp) / Z_exp at the experimental times with T <= 3
(signed mean > 0: SPH leads). SPH fronts typically lead M&M by ~10 % (no-slip floor friction and
the gate release are absent in SPH; see the discussion in docs/validation.md).
Writes docs/tables/validation_dam_break.md and docs/figures/validation_dam_break.png
(``--fixed-dt``: validation_dam_break_fixed_dt.md / .png, runs in results/validation/dam_break/n*_fixed).
"""

from __future__ import annotations

import argparse
import sys

import numpy as np
import validate_lib as vl

A = 0.05715


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument(
        "--n", type=int, nargs="+", default=None, help="particles across the column (default 15 25 40)"
    )
    ap.add_argument("--reuse", action="store_true", help="rebuild table and figure from the last runs' files")
    ap.add_argument("--fixed-dt", action="store_true",
                    help='time_step="fixed": the scene\'s fixed reference dt')
    args = ap.parse_args(argv)
    import jsph
    from jsph.io.hdf5 import read_diagnostics
    from jsph.reference import read
    from jsph.scenes.dam_break import reference_front, surge_front_error

    ns = args.n or ([10, 15] if args.quick else [15, 25, 40])
    command = "python experiments/validate_dam_break.py " + " ".join(
        argv if argv is not None else sys.argv[1:]
    )
    mode = "fixed" if args.fixed_dt else "adaptive"
    suffix = "_fixed" if args.fixed_dt else ""
    name = "dam_break_fixed_dt" if args.fixed_dt else "dam_break"
    results = []
    for n in ns:
        scene = jsph.make_scene("dam_break", dx=A / n, time_step=mode)
        if args.reuse:
            s = vl.previous_run(scene, "dam_break", f"n{n}{suffix}")
        else:
            s = vl.run(scene, "dam_break", f"n{n}{suffix}", n_frames=64)
        d = read_diagnostics(s.h5_path)
        err = surge_front_error(d["T"], d["front_Z_over_a"], t_max=3.0)
        results.append(
            {
                "n": n,
                "particles": scene.particles.n,
                "fluid": scene.scheme.n_fluid,
                "steps": s.n_steps,
                "T": d["T"],
                "Z": d["front_Z_over_a"],
                "err": err,
                "stopped": s.stopped,
            }
        )
    header = [
        "dx",
        "particles (fluid)",
        "steps",
        "mean abs err primary",
        "max abs err primary",
        "signed mean primary",
        "mean abs err alt",
        "max abs err alt",
        "signed mean alt",
    ]
    rows = [
        [
            f"a/{r['n']}",
            f"{r['particles']} ({r['fluid']})",
            r["steps"],
            r["err"]["front_mean_rel_error"],
            r["err"]["front_max_rel_error"],
            r["err"]["front_mean_signed_rel_error"],
            r["err"]["front_mean_rel_error_alt"],
            r["err"]["front_max_rel_error_alt"],
            r["err"]["front_mean_signed_rel_error_alt"],
        ]
        for r in results
    ]
    # pointwise table at the primary digitisation's times
    T1, Z1 = reference_front("primary")
    T2, Z2 = reference_front("alt")
    pts = []
    for T, Z in zip(T1[T1 <= 3.0], Z1[T1 <= 3.0]):
        pts.append([f"{T:.3f}", Z] + [float(np.interp(T, r["T"], r["Z"])) for r in results])
    n_alt = int(np.sum(T2 <= 3.0))
    text = "\n".join(
        [
            f"### 2D dam break, Martin & Moyce (1952), a = 2.25 in, n^2 = 2 ({mode} time step)",
            "",
            (
                f"Relative front error (Z_SPH - Z_exp) / Z_exp at the experimental times T <= 3: {int(np.sum(T1 <= 3))} "
                f"points of the primary digitisation, {n_alt} of the alternative one."
            ),
            "",
            vl.md_table(header, rows),
            "",
            "Front position Z/a at the primary digitisation's times:",
            "",
            vl.md_table(["T", "M&M"] + [f"SPH a/{r['n']}" for r in results], pts),
        ]
    )
    for row in rows:
        print(" | ".join(vl.fmt(c) for c in row))
    vl.write_table(name, text, command.strip())

    small = read("03_dam_break/martin_moyce_1952_surge_front_a1.125in_n2_2.csv")
    plt = vl.pyplot()
    fig, ax = plt.subplots(figsize=(6.5, 4.5), dpi=110)
    ax.plot(T1, Z1, "ks", mfc="none", label="M&M a=2.25 in (primary)")
    ax.plot(T2, Z2, "k^", mfc="none", ms=4, label="M&M a=2.25 in (alt digitisation)")
    ax.plot(small["T_t_sqrt_2g_over_a"], small["Z_over_a"], "kx", ms=4, label="M&M a=1.125 in")
    for r in results:
        ax.plot(r["T"], r["Z"], "-", label=f"jsph dx=a/{r['n']}")
    ax.axvline(3.0, color="0.7", lw=0.8)
    ax.set_xlim(0, max(3.3, float(max(r["T"].max() for r in results))))
    ax.set_ylim(1, 5)
    ax.set_xlabel("T = t sqrt(2g/a)")
    ax.set_ylabel("Z / a")
    ax.legend(fontsize=8)
    ax.set_title(f"2D dam break surge front ({mode} time step)")
    fig.tight_layout()
    fig.savefig(vl.figure_path(name))
    print("wrote", vl.figure_path(name))


if __name__ == "__main__":
    main()
