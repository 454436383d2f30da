"""Soak test: a small scene for >= 10^6 steps (or a wall-time limit), RSS and invariants every chunk.

    taskset -c 1 nice -n 10 python experiments/soak.py --steps 1000000 --chunk 5000 --re 10000 --hours 1

Public API only: ``jsph.make_scene`` and ``jsph.rollout`` (one compiled rollout of ``--chunk`` steps,
called again and again from the previous chunk's final frame). Recorded per chunk (CSV
``docs/tables/soak.csv``, plot ``docs/figures/soak.png``):

* rss_mib: resident set size of this process (/proc/self/status VmRSS). It must stay flat: a leak
  of one chunk's arrays (a few hundred KiB here) would grow it by ~100 MiB over the run.
* mass_change: max over materials of |sum m - sum m_0| (exact 0 expected: no code path writes mass).
* momentum_drift: |sum m v - P_0| / (M U) with U = 1 (periodic Taylor-Green: the pair forces are
  antisymmetric, so total momentum is conserved up to round-off; P_0 = 0 by symmetry).
* ke_ratio: fluid kinetic energy over the analytic decay E_0 exp(-16 pi^2 t / Re) (Taylor & Green
  1937): the energy drift of the scheme (it decays to round-off level after t ~ a few Re / 16 pi^2,
  from then on the velocities are round-off noise; the ratio is reported while E > 1e-6 E_0).
* neighbour builds and the time simulated.
"""

from __future__ import annotations

import _timing_env  # noqa: F401,I001  (first: no persistent compilation cache in timed runs)

import argparse
import csv
import math
import os
import sys
import time

import numpy as np


def rss_mib() -> float:
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024.0
    return float("nan")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=1_000_000)
    ap.add_argument("--chunk", type=int, default=20_000)
    ap.add_argument("--hours", type=float, default=1.0, help="stop after this wall time even if --steps is not reached")
    ap.add_argument("--dx", type=float, default=1 / 16)
    ap.add_argument("--re", type=float, default=100.0)
    ap.add_argument("--csv", default="docs/tables/soak.csv")
    ap.add_argument("--png", default="docs/figures/soak.png")
    args = ap.parse_args(argv)

    import equinox as eqx

    import jsph

    scene = jsph.make_scene("taylor_green", dx=args.dx, re=args.re, time_step="fixed")
    p0 = scene.particles
    m0 = np.asarray(p0.mass, np.float64)
    mat = np.asarray(p0.material)
    mass0 = {int(k): float(m0[mat == k].sum()) for k in np.unique(mat)}
    M = float(m0.sum())
    P0 = (m0[:, None] * np.asarray(p0.velocity, np.float64)).sum(0)
    ke0 = 0.5 * float((m0 * (np.asarray(p0.velocity, np.float64) ** 2).sum(1)).sum())
    os.makedirs(os.path.dirname(args.csv) or ".", exist_ok=True)
    rows, p, t_sim, steps, n_builds = [], p0, 0.0, 0, 0
    t0 = time.perf_counter()
    print(f"soak: taylor_green dx={args.dx} ({p0.n} particles), chunk {args.chunk} steps, target {args.steps} steps")
    while steps < args.steps and time.perf_counter() - t0 < 3600 * args.hours:
        out = jsph.rollout(scene, n_steps=args.chunk, particles=p)
        f = out.final
        p = eqx.tree_at(lambda q: (q.position, q.velocity, q.density, q.pressure, q.h), p,
                        (f.position, f.velocity, f.density, f.pressure, f.h))
        steps += args.chunk
        t_sim += float(f.time)
        n_builds += int(np.sum(np.asarray(out.info.rebuilt)))
        m = np.asarray(f.mass, np.float64)
        v = np.asarray(f.velocity, np.float64)
        mass_change = max(abs(float(m[mat == k].sum()) - mass0[k]) for k in mass0)
        mom = float(np.linalg.norm((m[:, None] * v).sum(0) - P0)) / M
        ke = 0.5 * float((m * (v**2).sum(1)).sum())
        exact = ke0 * math.exp(-16 * math.pi**2 * t_sim / args.re)
        row = {"steps": steps, "wall_s": round(time.perf_counter() - t0, 2), "t_sim": t_sim, "rss_mib": rss_mib(),
               "mass_change": mass_change, "momentum_drift": mom, "ke": ke,
               "ke_ratio": ke / exact if exact > 1e-6 * ke0 else float("nan"), "neighbor_builds": n_builds}
        rows.append(row)
        print(" ".join(f"{k}={v:.4g}" if isinstance(v, float) else f"{k}={v}" for k, v in row.items()), flush=True)
        with open(args.csv, "w", newline="") as fh:
            w = csv.DictWriter(fh, fieldnames=list(row))
            w.writeheader()
            w.writerows(rows)
        del out, f
    plot(rows, args.png)
    first, last = rows[min(2, len(rows) - 1)], rows[-1]
    print(f"steps {steps}, RSS {rows[0]['rss_mib']:.1f} -> {first['rss_mib']:.1f} (after warm-up) -> "
          f"{last['rss_mib']:.1f} MiB, max mass change {max(r['mass_change'] for r in rows):.3g}, "
          f"max momentum drift {max(r['momentum_drift'] for r in rows):.3g}")
    return 0


def plot(rows, png):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    s = np.array([r["steps"] for r in rows])
    fig, ax = plt.subplots(1, 3, figsize=(13, 3.6))
    ax[0].plot(s, [r["rss_mib"] for r in rows], ".-")
    ax[0].set(xlabel="steps", ylabel="RSS [MiB]", title="resident memory")
    ax[0].set_ylim(0, max(r["rss_mib"] for r in rows) * 1.2)
    ax[1].semilogy(s, [max(r["momentum_drift"], 1e-20) for r in rows], ".-", label="|P - P0| / (M U)")
    ax[1].semilogy(s, [max(r["mass_change"], 1e-20) for r in rows], ".-", label="mass change (0 -> 1e-20)")
    ax[1].set(xlabel="steps", title="invariants")
    ax[1].legend()
    ax[2].semilogy(s, [r["ke"] for r in rows], ".-", label="SPH")
    ax[2].semilogy(s, [r["ke"] / r["ke_ratio"] if r["ke_ratio"] == r["ke_ratio"] else float("nan") for r in rows],
                   "--", label="E0 exp(-16 pi^2 t / Re)")
    ax[2].set(xlabel="steps", ylabel="kinetic energy", title="energy vs the analytic decay")
    ax[2].legend()
    fig.tight_layout()
    os.makedirs(os.path.dirname(png) or ".", exist_ok=True)
    fig.savefig(png, dpi=110)


if __name__ == "__main__":
    sys.exit(main())
