"""Stability map of the particle diffusion model: constant vs variable (fixed / adaptive) h.

Shi et al. (2017): "the particle diffusion model can effectively reduce the number of particles,
but it also causes strong instability; the space variable smoothing length algorithm can
strengthen stability". For three graded scenes -- periodic Taylor-Green (no walls), hydrostatic
tank and dam break (Adami walls, gravity) -- and stretching ratios R = 1.5, 2, 5, 10 this runs
each h_mode and measures

* t_blow  time of the first blow-up flag (non-finite values, particles out of the box, density
          outside [0.5, 2] rho0), or survived to t_end;
* noise   density noise: rms over fluid particles of (rho_i - <rho>_i)/rho0, <rho>_i the Shepard
          kernel average sum_j V_j rho_j W_ij / sum_j V_j W_ij (particle-scale noise only; smooth
          fields such as the hydrostatic gradient cancel), max over the output frames;
* disorder  std over fluid particles of d_nn,i / dx_i (nearest-neighbour distance over own
          spacing; 0 on a lattice), at the last good frame;
* energy  drift: Taylor-Green |E_k(t)/E_k(0) / exp(-16 pi^2 t/Re) - 1| at the end (the exact
          decay); tank and dam break (E(t) - E(0)) / (M g H) with E = E_k + sum m g y (mechanical
          energy; the tank's stays 0 if nothing moves, the dam break loses some physically);
R = 1 (uniform lattice, every h equal) is run once per scene as the baseline.

* error   the scene's accuracy measure: Taylor-Green u_max decay error, tank pressure rms error
          / (rho0 g H), dam-break surge front mean error vs Martin & Moyce (1952) for T <= 1.5.

The Taylor-Green vortex runs with the scene's particle shifting (Sun et al. 2017), as a user
would run it; the first map (before the lead's fix d6cce2d of shifting's normalisation
W(dx_i, h_i), which was zero, giving inf, when a constant h is smaller than dx_i / 2 for the
coarse particles) ran it without. Adaptive h is run on the tank only (time budget).

The graded models are fine at every face of the fluid block (the dam break is told so with
``fine_faces="all"``: its own default region of interest is the front and the floor; its walls
are graded and fine where that fluid touches them, the floor and the left wall up to 2a). A small block can only reach a large R with a steep grading, so the growth factor
between layers is set so that R is reached at the block's centre, growth = (D - 1)/(D - R)
for a half-depth of D dx_min (clipped to [1.02, 2]; the attained R is reported). Small
resolutions keep the whole map under ~10 min on 2 CPU cores (all-pair neighbour search: the
sets have < 2500 particles).

    python experiments/stability_map.py            # -> docs/figures/vh_stability_map.png,
                                                   #    docs/tables/vh_stability.{md,csv}
    python experiments/stability_map.py --quick    # 2 ratios, 2 modes (smoke run)
    python experiments/stability_map.py --scenes taylor_green,dam_break
        # reruns those scenes' cells; the other scenes' rows are kept from the saved table
"""

from __future__ import annotations

import _timing_env  # noqa: F401,I001  (first: no persistent compilation cache in timed runs)

import argparse
import csv
import math
import os
import sys
import time

import jax.numpy as jnp
import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

from _vh_loop import run

import jsph
from jsph.physics.pairs import pair_geometry

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
RATIOS = (1.5, 2.0, 5.0, 10.0)
MODES = ("constant", "fixed", "adaptive")
G = 9.81
A_DAM = 0.05715

#: scene name -> (options, t_end, half-depth D of the fluid block in dx_min, H for energies)
SCENES = {
    "taylor_green": (dict(dx=1 / 30), 0.3, 15, None),
    "hydrostatic": (dict(dx=1 / 30), 0.2, 15, 1.0),
    "dam_break": (dict(dx=A_DAM / 16, fine_faces="all", scheme="standard"), 1.5 / math.sqrt(2 * G / A_DAM), 8, 2 * A_DAM),
}


def growth_for(ratio: float, depth: float) -> float:
    """Layer growth factor that reaches ``ratio`` after ~``depth`` dx_min of layers: sum of a
    geometric series of spacings 1, g, ..., R equals D  =>  g = (D - 1)/(D - R)."""
    if ratio <= 1.0:
        return 1.1
    g = (depth - 1.0) / (depth - ratio) if depth > ratio + 0.5 else 2.0
    return float(min(2.0, max(1.02, g)))


def state_metrics(scene, state) -> dict:
    """Density noise, disorder and mechanical energy of one state (host side)."""
    sch = scene.scheme
    nf = sch.n_fluid
    p = state.particles
    g = pair_geometry(sch.kernel, sch.box, p.position, p.h, state.nbrs.dense(), start=0, stop=nf,
                      h_average=sch.h_average)
    V = p.mass / p.density
    wself = sch.kernel.w(jnp.zeros_like(p.h[:nf]), p.h[:nf], sch.dim)
    num = jnp.sum(V[g.j] * p.density[g.j] * g.w, 1) + V[:nf] * p.density[:nf] * wself
    den = jnp.sum(V[g.j] * g.w, 1) + V[:nf] * wself
    rho0 = float(scene.params.rho0[0])
    noise = float(jnp.sqrt(jnp.mean(((p.density[:nf] - num / den) / rho0) ** 2)))
    r = jnp.where(g.mask, g.r, jnp.inf)
    dnn = jnp.min(r, axis=1) / p.spacing[:nf]
    v = p.velocity[:nf]
    m = p.mass[:nf]
    ek = float(0.5 * jnp.sum(m * jnp.sum(v * v, 1)))
    ep = float(jnp.sum(m * G * p.position[:nf, 1]))
    return dict(noise=noise, disorder=float(jnp.std(dnn)), ek=ek, ep=ep, mass=float(jnp.sum(m)),
                finite=bool(jnp.all(jnp.isfinite(p.position))))


def scene_error(name: str, scene, res) -> float:
    """The scene's accuracy measure at the last good frame (see module docstring)."""
    st = res["state"]
    p = st.particles
    nf = scene.scheme.n_fluid
    if name == "taylor_green":
        um = np.asarray(jnp.max(jnp.linalg.norm(p.velocity, axis=1)))
        u0 = res["diags"][0]["umax"]
        re = scene.options["re"]
        return float(abs(um / u0 / math.exp(-8 * math.pi**2 * float(st.time) / re) - 1.0))
    if name == "hydrostatic":
        y, pr = np.asarray(p.position[:nf, 1]), np.asarray(p.pressure[:nf])
        H, dx = scene.options["depth"], scene.options["dx"]
        err = (pr - 1000.0 * G * (H - y)) / (1000.0 * G * H)
        sel = (y > 3 * dx) & (y < H - 3 * dx)
        return float(np.sqrt(np.mean(err[sel] ** 2)))
    from jsph.scenes.dam_break import surge_front_error

    T = np.asarray([d["T"] for d in res["diags"]])
    Z = np.asarray([d["front"] for d in res["diags"]])
    return surge_front_error(T, Z, t_max=1.5)["front_mean_rel_error"]


def run_case(name: str, ratio: float, mode: str, n_chunks: int = 6) -> dict:
    opts, t_end, depth, H = SCENES[name]
    growth = growth_for(ratio, depth)
    scene = jsph.make_scene(name, graded=ratio, growth=growth, h_mode=mode, nnps="all_pairs", **opts)
    nf = scene.scheme.n_fluid
    sp = np.asarray(scene.particles.spacing[:nf])
    metrics = []
    a = scene.options.get("a", A_DAM)
    dx = scene.options["dx"]
    t_scale = math.sqrt(2 * G / a)

    def cb(state):
        m = state_metrics(scene, state)
        p = state.particles
        if name == "taylor_green":
            m["umax"] = float(jnp.max(jnp.linalg.norm(p.velocity, axis=1)))
        if name == "dam_break":
            x = np.asarray(p.position[:nf])
            floor = x[:, 1] < 3 * dx
            m["front"] = (float(x[floor, 0].max()) + 0.5 * dx) / a if floor.any() else float("nan")
            m["T"] = float(state.time) * t_scale
        metrics.append(m)
        return m

    t0 = time.perf_counter()
    res = run(scene, t_end, n_chunks, callback=cb, warmup=False)
    wall = time.perf_counter() - t0
    first, last = metrics[0], metrics[-1]
    if name == "taylor_green":
        re = scene.options["re"]
        energy = abs(last["ek"] / first["ek"] / math.exp(-16 * math.pi**2 * res["times"][-1] / re) - 1.0)
    else:
        energy = ((last["ek"] + last["ep"]) - (first["ek"] + first["ep"])) / (first["mass"] * G * H)
    return dict(scene=name, ratio=ratio, ratio_attained=float(sp.max() / sp.min()), growth=growth, h_mode=mode,
                n_particles=scene.n_particles, n_fluid=nf, t_end=t_end,
                t_blow=res["t_stop"] if res["stopped"] else float("nan"), stopped=res["stopped"] or "",
                survived_fraction=(res["t_stop"] / t_end) if res["stopped"] else 1.0,
                noise0=first["noise"], noise=max(m["noise"] for m in metrics), disorder0=first["disorder"],
                disorder=last["disorder"], energy=energy, error=scene_error(name, scene, res), wall_s=wall)


def write_table(rows, path_base):
    os.makedirs(os.path.dirname(path_base), exist_ok=True)
    keys = list(rows[0].keys())
    with open(path_base + ".csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=keys)
        w.writeheader()
        w.writerows(rows)
    cols = ["scene", "ratio", "ratio_attained", "growth", "h_mode", "n_fluid", "survived_fraction", "t_blow",
            "noise0", "noise", "disorder", "energy", "error"]
    with open(path_base + ".md", "w") as f:
        f.write("| " + " | ".join(cols) + " |\n|" + "---|" * len(cols) + "\n")
        f.writelines("| " + " | ".join(_fmt(r[c]) for c in cols) + " |\n" for r in rows)


def _fmt(v):
    if isinstance(v, float):
        return "—" if math.isnan(v) else f"{v:.3g}"
    return str(v)


def plot_map(rows, path):
    """Two rows of panels per scene: log10 density noise, and the accuracy error relative to the
    scene's uniform baseline; red = blow-up, grey = cannot run, blank = not run."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    scenes = list(dict.fromkeys(r["scene"] for r in rows))
    ratios = sorted(set(r["ratio"] for r in rows))
    modes = [m for m in MODES if any(r["h_mode"] == m and r["ratio"] > 1 for r in rows)]
    fig, axes = plt.subplots(2, len(scenes), figsize=(4.6 * len(scenes), 2 * (0.75 * len(modes) + 1.2)),
                             squeeze=False)
    metrics = (("noise", "log10 density noise", -5.5, -1.5),
               ("error_rel", "log10 (error / error of uniform)", -1.0, 2.0))
    for col, sc in enumerate(scenes):
        base = next((r for r in rows if r["scene"] == sc and r["ratio"] == 1.0), None)
        cells = []
        for r in rows:
            if r["scene"] != sc:
                continue
            for m in (modes if r["ratio"] == 1.0 else [r["h_mode"]]):
                if m in modes:
                    cells.append((modes.index(m), ratios.index(r["ratio"]), r))
        for row, (key, label, vmin, vmax) in enumerate(metrics):
            ax = axes[row, col]
            grid = np.full((len(modes), len(ratios)), np.nan)
            for i, j, r in cells:
                v = r["noise"] if key == "noise" else r["error"] / base["error"] if base else np.nan
                grid[i, j] = np.log10(v) if v > 0 else np.nan
            im = ax.imshow(grid, cmap="viridis", vmin=vmin, vmax=vmax, aspect="auto")
            for i, j, r in cells:
                if r["stopped"].startswith("invalid"):
                    ax.add_patch(plt.Rectangle((j - 0.5, i - 0.5), 1, 1, color="grey"))
                    txt = "cannot\nrun"
                elif r["stopped"]:
                    ax.add_patch(plt.Rectangle((j - 0.5, i - 0.5), 1, 1, color="crimson", alpha=0.85))
                    txt = f"blow-up\n{r['survived_fraction'] * 100:.0f}%"
                else:
                    txt = f"{r['noise']:.1e}" if key == "noise" else f"{r['error']:.2g}"
                ax.text(j, i, txt, ha="center", va="center", fontsize=7, color="w")
            ax.set_xticks(range(len(ratios)), [("unif." if x == 1.0 else f"R={x:g}") for x in ratios], fontsize=8)
            ax.set_yticks(range(len(modes)), modes, fontsize=8)
            ax.set_title(f"{sc}: {'density noise' if key == 'noise' else 'error (see table)'}", fontsize=9)
            if col == len(scenes) - 1:
                fig.colorbar(im, ax=ax, label=label, shrink=0.9)
    fig.suptitle("Graded models (fine at the block faces), constant vs variable h; red = blow-up, grey = cannot "
                 "run, blank = not run. Error: TG u_max decay, tank pressure rms, dam-break front vs M&M (T <= 1.5)",
                 fontsize=9)
    fig.tight_layout()
    os.makedirs(os.path.dirname(path), exist_ok=True)
    fig.savefig(path, dpi=130)
    plt.close(fig)


def read_table(path):
    rows = []
    with open(path) as f:
        for r in csv.DictReader(f):
            out = {}
            for k, v in r.items():
                try:
                    out[k] = v if k in ("scene", "h_mode", "stopped") else int(v) if k in ("n_particles", "n_fluid") \
                        else float(v)
                except ValueError:
                    out[k] = v
            rows.append(out)
    return rows


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="2 ratios x 2 modes of the Taylor-Green only (smoke run)")
    ap.add_argument("--scenes", default=",".join(SCENES))
    ap.add_argument("--out", default=os.path.join(ROOT, "docs"))
    ap.add_argument("--replot", action="store_true", help="redraw the figure from the saved table only")
    args = ap.parse_args(argv)
    if args.replot:
        rows = read_table(os.path.join(args.out, "tables", "vh_stability.csv"))
        plot_map(rows, os.path.join(args.out, "figures", "vh_stability_map.png"))
        return
    scenes = args.scenes.split(",")
    ratios, modes = (RATIOS, MODES) if not args.quick else ((2.0, 10.0), ("constant", "fixed"))
    if args.quick:
        scenes = ["taylor_green"]
    rows = []
    t0 = time.perf_counter()
    for sc in scenes:
        for ratio in ((1.0,) + tuple(ratios)):
            for mode in (modes if ratio > 1.0 else ("fixed",)):  # R = 1: the uniform baseline
                if sc != "hydrostatic" and mode == "adaptive" and not args.quick:
                    continue  # keeps the map under 10 min; adaptive is shown on the tank
                try:
                    r = run_case(sc, ratio, mode)
                except ValueError as e:  # e.g. the coarse support exceeds half a periodic box
                    print(f"{sc:12s} R={ratio:4g} {mode:8s} cannot run: {e}", flush=True)
                    nan = float("nan")
                    r = dict(scene=sc, ratio=ratio, ratio_attained=nan, growth=growth_for(ratio, SCENES[sc][2]),
                             h_mode=mode, n_particles=0, n_fluid=0, t_end=SCENES[sc][1], t_blow=nan,
                             stopped=f"invalid: {str(e).split(' (')[0]}", survived_fraction=nan, noise0=nan,
                             noise=nan, disorder0=nan, disorder=nan, energy=nan, error=nan, wall_s=0.0)
                    rows.append(r)
                    continue
                rows.append(r)
                print(f"{sc:12s} R={ratio:4g} (got {r['ratio_attained']:.2f}, growth {r['growth']:.3f}) "
                      f"{mode:8s} N={r['n_particles']:5d} survived {r['survived_fraction']:.2f} "
                      f"noise {r['noise']:.2e} disorder {r['disorder']:.3f} energy {r['energy']:+.2e} "
                      f"error {r['error']:.3g}  ({r['wall_s']:.0f} s) {r['stopped']}", flush=True)
    suffix = "_quick" if args.quick else ""
    saved = os.path.join(args.out, "tables", f"vh_stability{suffix}.csv")
    if set(scenes) != set(SCENES) and os.path.exists(saved):  # keep the rows of the scenes not rerun
        kept = [r for r in read_table(saved) if r["scene"] not in scenes]
        rows = sorted(kept + rows, key=lambda r: list(SCENES).index(r["scene"]) if r["scene"] in SCENES else 99)
    write_table(rows, os.path.join(args.out, "tables", f"vh_stability{suffix}"))
    plot_map(rows, os.path.join(args.out, "figures", f"vh_stability_map{suffix}.png"))
    print(f"total {time.perf_counter() - t0:.0f} s")


if __name__ == "__main__":
    main()
