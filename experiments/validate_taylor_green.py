"""Taylor-Green vortex (2D periodic, Re = 100): decay against exp(-8 pi^2 t / Re) at three resolutions.

    python experiments/validate_taylor_green.py                 # dx = 1/25, 1/50, 1/100 to t = 1 (~5-10 min)
    python experiments/validate_taylor_green.py --quick         # dx = 1/20, 1/30, 1/40 to t = 0.5
    python experiments/validate_taylor_green.py --sensitivity   # what the error depends on (dx = 1/40, ~5 min)
    python experiments/validate_taylor_green.py --compare       # + the former and the plain-shift schemes
                                                                #   side by side, error vs CPU time (~15 min)

Reference: ``../shared/reference/05_analytic/taylor_green_2d_Re100_decay.csv`` (exact decay of
max|u| / U). Scene defaults (``jsph/scenes/taylor_green.py``): c0 = 10 U, no background pressure
(Tait, gamma = 7), difference-form pressure gradient, Laplacian-corrected Morris viscosity, consistent
particle shifting, delta-SPH 0.1, cubic spline h = 1.23 dx.
Measured per resolution, at t_end and as the maximum over the run:
  * u_max / u_max(0) against the exact decay (the issue's figure; a one-particle statistic);
  * the mode amplitude A (least-squares projection of the velocities on the TGV mode) against
    the exact decay, and the decay rate fitted to log A (against b = -8 pi^2 / Re);
  * the L2 velocity error at t_end, ||u - u_exact|| / ||u_exact|| at the particle positions.
Convergence orders are least-squares slopes of log(error) against log(dx).
Writes docs/tables/validation_taylor_green.md and docs/figures/validation_taylor_green.png.
"""

from __future__ import annotations

import argparse
import math
import sys

import numpy as np
import validate_lib as vl

RE = 100.0
B = -8 * math.pi**2 / RE


#: the schemes compared by --compare (scene options); the last is the scene's default
from jsph.scenes.taylor_green import FORMER_SCHEME, PREVIOUS_DEFAULT  # noqa: E402  (options only)

SCHEMES = {
    "former (p_b = rho U^2, plain shift, no delta)": FORMER_SCHEME,
    "plain shift, p_b = 0, delta 0.1": {"background_pressure": 0.0, "ale": False, "delta": 0.1, **PREVIOUS_DEFAULT},
    "consistent shift (ALE), p_b = 0, delta 0.1": PREVIOUS_DEFAULT,
    "consistent shift + difference-form pressure + corrected viscosity (default)": {},
}


def one(dx: float, t_end: float, dtype: str, n_frames: int, tag: str = "", **options):
    import time

    import jsph
    from jsph.io.hdf5 import read_diagnostics, read_frame
    from jsph.scenes.taylor_green import exact_velocity

    scene = jsph.make_scene("taylor_green", dx=dx, t_end=t_end, dtype=dtype, **options)
    t0 = time.process_time()
    s = vl.run(scene, "taylor_green", f"n{round(1 / dx)}_{dtype}{tag}", n_frames=n_frames)
    cpu = time.process_time() - t0
    d = read_diagnostics(s.h5_path)
    fr = read_frame(s.h5_path, -1)
    u, v = exact_velocity(fr["position"], fr["time"], RE)
    ue = np.stack([u, v], 1)
    l2 = float(np.sqrt(np.mean(np.sum((fr["velocity"] - ue) ** 2, 1)) / np.mean(np.sum(ue**2, 1))))
    val = s.validation
    return {
        "dx": dx,
        "n": scene.particles.n,
        "steps": s.n_steps,
        "time": d["time"],
        "umax": d["umax"] / d["umax"][0],
        "amp": d["amplitude"] / d["amplitude"][0],
        "l2": l2,
        "val": val,
        "rate": s.particle_steps_per_s,
        "stopped": s.stopped,
        "cpu": cpu,
    }


def compare(ns, t_end, dtype, command):
    """The schemes of SCHEMES side by side at each resolution: errors at t_end and CPU time (this process)."""
    rows, res = [], {}
    for k, (label, options) in enumerate(SCHEMES.items()):
        res[label] = [one(1.0 / n, t_end, dtype, n_frames=40, tag=f"_s{k}", **options) for n in ns]
        for r in res[label]:
            v = r["val"]
            rows.append([label, f"1/{round(1 / r['dx'])}", r["steps"], r["cpu"], v["umax_rel_error_final"],
                         v["amplitude_rel_error_final"], v["decay_rate_rel_error"], r["l2"]])
            print(" | ".join(vl.fmt(c) for c in rows[-1]), flush=True)
    text = "\n".join([
        f"### Taylor-Green, Re = 100, {dtype}, t = {t_end:g}: schemes side by side",
        "",
        "CPU = process time of the whole run (compilation included) on this machine; errors against exp(b t).",
        "",
        vl.md_table(["scheme", "dx", "steps", "CPU s", f"u_max err t={t_end:g}", f"A err t={t_end:g}",
                     "decay-rate err", "L2 vel err"], rows),
    ])
    vl.write_table("taylor_green_schemes", text, command.strip())
    plt = vl.pyplot()
    fig, ax = plt.subplots(1, 2, figsize=(11, 4.2), dpi=110)
    for label, rr in res.items():
        cpu = [r["cpu"] for r in rr]
        ax[0].loglog(cpu, [max(r["val"]["amplitude_rel_error_final"], 1e-5) for r in rr], "o-", label=label)
        ax[1].loglog([r["dx"] for r in rr], [max(r["val"]["decay_rate_rel_error"], 1e-5) for r in rr], "o-",
                     label=label)
    ax[0].set_xlabel("CPU time [s] (one core)")
    ax[0].set_ylabel(f"mode-amplitude error at t = {t_end:g}")
    ax[0].set_title("accuracy against cost (dx = " + ", ".join(f"1/{n}" for n in ns) + ")")
    ax[1].set_xlabel("dx")
    ax[1].set_ylabel("decay-rate error")
    ax[1].set_title("convergence")
    for a in ax:
        a.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(vl.figure_path("taylor_green_schemes"))
    print("wrote", vl.figure_path("taylor_green_schemes"))


def sensitivity(command: str):
    """Decay error at dx = 1/40, t = 0.5 for variants of the scheme: what sets the TGV error."""
    import jsph

    def scene(**kw):
        return jsph.make_scene("taylor_green", dx=1 / 40, t_end=0.5, **kw)

    base = scene()
    variants = [
        ("default (difference-form pressure, corrected viscosity, consistent shift Ma = U / c0, p_b = 0, "
         "delta 0.1, c0 = 10 U, float32)", base),
        ("symmetric pressure form (momentum-conserving)", scene(pressure="symmetric")),
        ("plain Morris viscosity", scene(viscous_correction=False)),
        ("symmetric pressure + plain viscosity (default of sessions 8-15)",
         scene(pressure="symmetric", viscous_correction=False)),
        ("shifting x0.25", base.with_params(shifting=base.params.shifting * 0.25)),
        ("shifting x0.5", base.with_params(shifting=base.params.shifting * 0.5)),
        ("shifting x2", base.with_params(shifting=base.params.shifting * 2)),
        ("shifting x4", base.with_params(shifting=base.params.shifting * 4)),
        ("no shifting", scene(shifting=False)),
        ("background pressure rho U^2", scene(background_pressure=1.0)),
        ("background pressure 0.25 rho U^2", scene(background_pressure=0.25)),
        ("plain shift (no ALE corrections)", scene(ale=False)),
        ("no delta-SPH", scene(delta=0.0)),
        ("c0 = 20 U", scene(c0=20.0)),
        ("float64", None),  # built last: needs JAX's 64-bit mode, which the library never switches on itself
    ]
    rows = []
    for k, (label, sc) in enumerate(variants):
        if sc is None:
            import jax

            jax.config.update("jax_enable_x64", True)
            sc = scene(dtype="float64")
        s = vl.run(sc, "taylor_green_sensitivity", f"v{k}", n_frames=10)
        v = s.validation
        if v is None:  # the run stopped (blow-up, lost particles): say where instead of the errors
            rows.append([label, f"stopped: {s.stopped}", "-", "-"])
        else:
            rows.append(
                [label, v["umax_rel_error_final"], v["amplitude_rel_error_final"], v["decay_rate_rel_error"]]
            )
        print(" | ".join(vl.fmt(c) for c in rows[-1]), flush=True)
    text = "\n".join(
        [
            "### Taylor-Green: what the decay error depends on (dx = 1/40, t = 0.5)",
            "",
            vl.md_table(["variant", "u_max err t=0.5", "A err t=0.5", "decay-rate err"], rows),
        ]
    )
    vl.write_table("taylor_green_sensitivity", text, command.strip())


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="dx = 1/20, 1/30, 1/40 to t = 0.5")
    ap.add_argument("--sensitivity", action="store_true", help="variants at dx = 1/40 (a second table)")
    ap.add_argument("--compare", action="store_true", help="the schemes of SCHEMES side by side (another table)")
    ap.add_argument("--n", type=int, nargs="+", default=None, help="particles per side (default 25 50 100)")
    ap.add_argument("--t-end", type=float, default=None)
    ap.add_argument("--dtype", default="float32")
    args = ap.parse_args(argv)
    ns = args.n or ([20, 30, 40] if args.quick else [25, 50, 100])
    t_end = args.t_end or (0.5 if args.quick else 1.0)
    command = "python experiments/validate_taylor_green.py " + " ".join(
        argv if argv is not None else sys.argv[1:]
    )
    if args.sensitivity:
        return sensitivity(command)
    if args.compare:
        return compare(ns, t_end, args.dtype, command)
    if args.dtype == "float64":  # the library never switches JAX's 64-bit mode on by itself
        import jax

        jax.config.update("jax_enable_x64", True)
    results = [one(1.0 / n, t_end, args.dtype, n_frames=40) for n in ns]

    from jsph.reference import read

    ref = read("05_analytic/taylor_green_2d_Re100_decay.csv")
    rows = []
    for r in results:
        v = r["val"]
        rows.append(
            [
                f"1/{round(1 / r['dx'])}",
                r["n"],
                r["steps"],
                v["umax_rel_error_final"],
                v["umax_rel_error_max"],
                v["amplitude_rel_error_final"],
                v["amplitude_rel_error_max"],
                v["decay_rate_fit"],
                v["decay_rate_rel_error"],
                r["l2"],
            ]
        )
    dxs = [r["dx"] for r in results]
    orders = [
        "order (fit)",
        "",
        "",
        vl.fitted_order(dxs, [r[3] for r in rows]),
        vl.fitted_order(dxs, [r[4] for r in rows]),
        vl.fitted_order(dxs, [r[5] for r in rows]),
        vl.fitted_order(dxs, [r[6] for r in rows]),
        "",
        vl.fitted_order(dxs, [r[8] for r in rows]),
        vl.fitted_order(dxs, [r[9] for r in rows]),
    ]
    header = [
        "dx",
        "particles",
        "steps",
        f"u_max err t={t_end:g}",
        "u_max err max",
        f"A err t={t_end:g}",
        "A err max",
        "fitted b",
        "b rel err",
        f"L2 vel err t={t_end:g}",
    ]
    # the reference CSV at its own times (check that the scene's exact decay is the published one)
    t_ref, u_ref = ref["t"], ref["umax_over_U"]
    sel = t_ref <= t_end + 1e-12
    ref_check = float(np.max(np.abs(u_ref[sel] - np.exp(B * t_ref[sel]))))
    text = "\n".join(
        [
            f"### Taylor-Green vortex, Re = 100, {args.dtype}, t_end = {t_end:g}",
            "",
            (
                "Errors relative to the exact decay exp(-8 pi^2 t / Re) (exact b = "
                f"{B:.4f}); u_max and A normalised by their sampled values at t = 0."
            ),
            "",
            vl.md_table(header, rows + [orders]),
            "",
            (
                f"Reference `05_analytic/taylor_green_2d_Re100_decay.csv` agrees with exp(b t) to {ref_check:.1e} "
                f"at its {int(sel.sum())} times <= {t_end:g}."
            ),
        ]
    )
    for r in results:
        print(f"dx=1/{round(1 / r['dx'])}: " + ", ".join(f"{k}={vl.fmt(v)}" for k, v in r["val"].items()))
    print("orders:", orders)
    vl.write_table("taylor_green", text, command.strip())

    plt = vl.pyplot()
    fig, ax = plt.subplots(1, 2, figsize=(11, 4.2), dpi=110)
    tt = np.linspace(0, t_end, 200)
    ax[0].plot(tt, np.exp(B * tt), "k-", lw=2, label="exact exp(-8π²t/Re)")
    ax[0].plot(t_ref[sel], u_ref[sel], "ko", mfc="none", label="reference CSV")
    for r in results:
        lab = f"dx=1/{round(1 / r['dx'])}"
        (line,) = ax[0].plot(r["time"], r["umax"], "-", lw=1, label=f"u_max {lab}")
        ax[0].plot(r["time"], r["amp"], "--", color=line.get_color(), lw=1, label=f"A {lab}")
    ax[0].set_xlabel("t")
    ax[0].set_ylabel("u_max/u_max(0), A/A(0)")
    ax[0].legend(fontsize=7)
    ax[0].set_title("Taylor-Green decay, Re = 100")
    for k, lab in (
        (3, "u_max err (t_end)"),
        (5, "A err (t_end)"),
        (8, "decay-rate err"),
        (9, "L2 velocity err"),
    ):
        ax[1].loglog(dxs, [row[k] for row in rows], "o-", label=lab)
    ax[1].loglog(dxs, [rows[0][9] * (d / dxs[0]) ** 2 for d in dxs], "k:", label="slope 2")
    ax[1].loglog(dxs, [rows[0][9] * (d / dxs[0]) for d in dxs], "k--", label="slope 1")
    ax[1].set_xlabel("dx")
    ax[1].set_ylabel("relative error")
    ax[1].legend(fontsize=7)
    ax[1].set_title("convergence")
    fig.tight_layout()
    fig.savefig(vl.figure_path("taylor_green"))
    print("wrote", vl.figure_path("taylor_green"))


if __name__ == "__main__":
    main()
