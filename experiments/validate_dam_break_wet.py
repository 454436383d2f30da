"""2D dam break on a wet bed against Stoker (1957): the bore position x_b(t) and its speed.

    taskset -c 1 python experiments/validate_dam_break_wet.py           # H/dx = 12, 16, 24 (~4 min, 1 core)
    taskset -c 1 python experiments/validate_dam_break_wet.py --quick   # H/dx = 12, 16
    python experiments/validate_dam_break_wet.py --reuse                # table + figure from the last runs

Configuration (the dam_break scene's options): a 2H x H column, H = 0.3 m (``a=0.6 height=0.5``),
on a bed d = 0.25 H (``wet_bed=0.125``), tank 6.75 a = 13.5 H long (``tank_length=6.75``), to
t = 10.5 sqrt(H / g). Shallow-water theory (Stoker 1957, ``jsph/scenes/_stoker.py``): a bore of
speed U = 0.9406 sqrt(g H) and depth h_m = 0.5517 H. It holds at the bore while
  * the collapse of the column has become a long wave: t sqrt(g/H) >= 4 (the collapse, with vertical
    accelerations of order g, lasts ~1-2 sqrt(H/g); the fit starts at twice that,
    ``_dam_break_extras.stoker_window``, t_from = 4; the table adds the fits from 2 and from 6);
  * the rarefaction reflected from the back wall (it reaches the wall at t = 2 for a 2H column) has
    not caught the bore (t = 14.7 for d/H = 0.25), and the bore is more than 2H from the far wall
    (t = 10.1): the window is 4 <= t sqrt(g/H) <= 10.1.
Bore position: the scene's ``bore_x_over_a`` diagnostic, the foremost x where the depth (fluid
volume per bin of 4 dx) exceeds d + (h_m - d) / 2, halfway up Stoker's bore.
Writes docs/tables/validation_dam_break_wet.md and docs/figures/validation_dam_break_wet.png.
"""

from __future__ import annotations

import argparse
import math
import sys

import numpy as np
import validate_lib as vl

A, HEIGHT, WET, TANK, G = 0.6, 0.5, 0.125, 6.75, 9.81
H = A * HEIGHT
T_END = 10.5  # in sqrt(H / g)
TIMES = (2.0, 4.0, 6.0, 8.0, 10.0)  # pointwise table
PROFILES = (1.5, 6.0)  # depth profiles in the figure


def depth_profile(path, t_s, nf, L, dx):
    """(x / H from the gate, depth / H) of the frame nearest t sqrt(g/H) = t_s (the scene's bins of 4 dx)."""
    from jsph.io.hdf5 import read_frame
    from jsph.scenes._dam_break_extras import depth_profile as profile

    times = read_diag(path)["time"] * math.sqrt(G / H)
    fr = read_frame(path, int(np.argmin(np.abs(times - t_s))))
    c, depth = profile(fr["position"][:nf], fr["mass"][:nf] / fr["density"][:nf], L=L, dx=dx)
    return (c - A) / H, depth / H


def read_diag(path):
    from jsph.io.hdf5 import read_diagnostics

    return read_diagnostics(path)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--n", type=int, nargs="+", default=None, help="particles across a (default 24 32 48)")
    ap.add_argument("--reuse", action="store_true", help="rebuild table and figure from the last runs' files")
    args = ap.parse_args(argv)
    import jsph
    from jsph.scenes._dam_break_extras import bore_speed_error
    from jsph.scenes._stoker import stoker, stoker_depth

    ns = args.n or ([24, 32] if args.quick else [24, 32, 48])
    command = "python experiments/validate_dam_break_wet.py " + " ".join(argv if argv is not None else sys.argv[1:])
    t_scale = math.sqrt(H / G)
    results = []
    for n in ns:
        scene = jsph.make_scene("dam_break", a=A, height=HEIGHT, wet_bed=WET, tank_length=TANK, dx=A / n,
                                t_end=T_END * t_scale)
        s = vl.previous_run(scene, "dam_break_wet", f"n{n}") if args.reuse else vl.run(
            scene, "dam_break_wet", f"n{n}", n_frames=int(4 * T_END))
        dg = read_diag(s.h5_path)
        dx, L = scene.options["dx"], TANK * A
        d = round(WET * n) * dx
        err, early, late = (bore_speed_error(dg["time"], dg["bore_x_over_a"] * A, a=A, H=H, d=d, L=L, g=G, t_from=t0)
                            for t0 in (4.0, 2.0, 6.0))
        results.append({"n": n, "scene": scene, "s": s, "t": dg["time"] / t_scale, "early": early, "late": late,
                        "x": (dg["bore_x_over_a"] * A - A) / H, "err": err, "d": d, "dx": dx, "L": L})
    st = stoker(results[0]["d"] / H)
    win = (results[0]["err"]["t_from"], results[0]["err"]["t_to"])
    header = ["H/dx", "d/dx", "particles (fluid)", "steps", "wall [s]", "SPH speed", "Stoker U", "speed error",
              "mean offset (x_b - U t)/H", "speed error from t = 2", "from t = 6"]
    rows = [[f"{H / r['dx']:.0f}", f"{r['d'] / r['dx']:.0f}", f"{r['scene'].particles.n} ({r['scene'].scheme.n_fluid})",
             r["s"].n_steps, r["s"].wall_time, r["err"]["sph_speed"], st.bore_speed,
             r["err"]["bore_speed_rel_error"], r["err"]["bore_offset_over_H"],
             r["early"]["bore_speed_rel_error"], r["late"]["bore_speed_rel_error"]] for r in results]
    pts = [[f"{t:g}", st.bore_speed * t] + [float(np.interp(t, r["t"], r["x"])) for r in results] for t in TIMES]
    text = "\n".join([
        f"### 2D dam break on a wet bed, d/H = {results[0]['d'] / H:g}, against Stoker (1957)",
        "",
        (f"Column 2H x H, H = {H:g} m, tank {TANK * A / H:g} H. Stoker: U = {st.bore_speed:.4f} sqrt(gH), "
         f"h_m = {st.depth:.4f} H. Speeds in sqrt(gH): least-squares slope of the bore position over "
         f"{win[0]:g} <= t sqrt(g/H) <= {win[1]:.3g} (frames every 0.25); offset: mean of (x_b - U t) / H there "
         "(x from the gate x = a; < 0: SPH behind). The last two columns: the same fit from t sqrt(g/H) = 2 "
         "and from 6 to the same end (the SPH bore slows down over the run)."),
        "",
        vl.md_table(header, rows),
        "",
        "Bore position (x_b - a) / H:",
        "",
        vl.md_table(["t sqrt(g/H)", "Stoker U t"] + [f"SPH H/{H / r['dx']:.0f}" for r in results], pts),
    ])
    for row in rows:
        print(" | ".join(vl.fmt(c) for c in row))
    vl.write_table("dam_break_wet", text, command.strip())

    plt = vl.pyplot()
    fig, (ax, ax2) = plt.subplots(1, 2, figsize=(11, 4.2), dpi=110)
    tt = np.linspace(0, T_END, 50)
    ax.plot(tt, st.bore_speed * tt, "k-", lw=1.5, label=f"Stoker U = {st.bore_speed:.3f} sqrt(gH)")
    for r in results:
        ax.plot(r["t"], r["x"], ".-", ms=3, label=f"jsph H/dx = {H / r['dx']:.0f}")
    ax.axvspan(*win, color="0.92", label="fit window")
    ax.set_xlabel("t sqrt(g/H)")
    ax.set_ylabel("bore position (x_b - a) / H")
    ax.legend(fontsize=8)
    ax.set_title("wet-bed dam break: bore position")
    r = results[-1]
    for t_s, style in zip(PROFILES, ("-", "--")):
        xs, hs = depth_profile(r["s"].h5_path, t_s, r["scene"].scheme.n_fluid, r["L"], r["dx"])
        ax2.plot(xs, hs, "C1" + style, label=f"jsph H/{H / r['dx']:.0f}, t = {t_s:g}")
        xx = np.linspace(-A / H, (r["L"] - A) / H, 800)
        ax2.plot(xx, stoker_depth(xx, t_s, r["d"] / H), "k" + style, lw=1, label=f"Stoker, t = {t_s:g}")
    ax2.set_xlabel("(x - a) / H")
    ax2.set_ylabel("depth / H (fluid volume per bin of 4 dx)")
    ax2.set_title("depth profiles (Stoker upstream invalid after the back-wall reflection, t > 2)", fontsize=8)
    ax2.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(vl.figure_path("dam_break_wet"))
    print("wrote", vl.figure_path("dam_break_wet"))


if __name__ == "__main__":
    main()
