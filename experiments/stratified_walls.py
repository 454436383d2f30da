"""A two-layer tank at rest (issue 10: wall pressure per neighbouring phase): spurious currents with the wall
state per phase against the one state summed over both phases.

    taskset -c 1 python experiments/stratified_walls.py [--t-end 1.0] [--res 10]

hysing_tc1's closed box (1 x 2, no-slip top and bottom, free-slip sides that push along their normal only),
liquid (rho 1000, mu 10) below y = 1, the light phase above (rho 100, mu 1: TC1's; and rho 1, mu 0.1: TC2's),
sigma = 0 (a flat interface has no curvature), g = 0.98. Start: each layer in its own hydrostatic state
(p linear in y with the layer's weight, rho = EOS^-1(p) per phase), at rest. The exact solution stays at rest,
so the fluid's largest speed is the spurious current; it is reported over 0..t_end with the wall state per
phase (``--set wall_phases=per_phase``) and with one state from all fluid neighbours (``together``, the bubble
scenes' default), at the contact line (the side walls at the interface), in the tank's centre and overall. Writes docs/tables/stratified_walls.md.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from validate_lib import ROOT, md_table  # noqa: E402

Y_I, TOP = 1.0, 2.0


def two_layer(rho_light, mu_light, res, per_phase, t_end):
    import dataclasses

    import equinox as eqx
    import jax.numpy as jnp

    import jsph
    from jsph.scheme.stages import WallBoundary

    scene = jsph.make_scene("hysing_tc1", dx=0.25 / res, sigma=0.0, rho_light=rho_light, mu_light=mu_light,
                            t_end=t_end)
    p, params, nf, scheme = scene.particles, scene.params, scene.scheme.n_fluid, scene.scheme
    rho0, g0 = np.asarray(params.rho0), -float(np.asarray(params.gravity)[1])
    y = np.asarray(p.position)[:, 1]
    mat = np.asarray(p.material).copy()
    mat[:nf] = np.where(y[:nf] > Y_I, 1, 0)
    pb = np.asarray(params.background_pressure)
    hydro = np.where(mat[:nf] == 1, rho0[1] * g0 * (TOP - y[:nf]),
                     rho0[1] * g0 * (TOP - Y_I) + rho0[0] * g0 * (Y_I - y[:nf])) + pb[mat[:nf]]
    m_f = mat[:nf]
    rho = np.asarray(scheme.eos.density(jnp.asarray(hydro), rho0[m_f], np.asarray(params.c0)[m_f],
                                        np.asarray(params.gamma)[m_f], pb[m_f]))
    dens, pres, mass = (np.asarray(a).copy() for a in (p.density, p.pressure, p.mass))
    vol = mass[:nf] / np.asarray(p.density)[:nf]  # the particles' own volumes
    dens[:nf], pres[:nf], mass[:nf] = rho, hydro, rho * vol
    p = eqx.tree_at(lambda q: (q.material, q.density, q.pressure, q.mass), p,
                    (jnp.asarray(mat, p.material.dtype), jnp.asarray(dens, p.density.dtype),
                     jnp.asarray(pres, p.pressure.dtype), jnp.asarray(mass, p.mass.dtype)))
    stages = tuple(dataclasses.replace(s, per_phase=per_phase) if isinstance(s, WallBoundary) else s
                   for s in scheme.stages)
    scheme = eqx.tree_at(lambda s: s.stages, scheme, stages)
    return dataclasses.replace(scene, particles=p, scheme=scheme)


def run_one(rho_light, mu_light, res, per_phase, t_end, frames=40):
    import h5py

    import jsph

    scene = two_layer(rho_light, mu_light, res, per_phase, t_end)
    nf = scene.scheme.n_fluid
    with tempfile.TemporaryDirectory() as out:
        c0 = time.process_time()
        s = jsph.simulate(scene, out=out, n_frames=frames, progress=False, png=False)
        cpu = time.process_time() - c0
        with h5py.File(s.h5_path, "r") as f:
            t = f["time"][:]
            v = f["particles"]["velocity"][:, :nf]
            x = f["particles"]["position"][:, :nf]
    speed = np.linalg.norm(v, axis=-1)  # [F, nf]
    k = int(np.argmax(speed.max(axis=1)))
    j = int(np.argmax(speed[k]))
    dx = 0.25 / res
    x0 = np.asarray(scene.particles.position)[:nf]
    band = np.abs(x0[:, 1] - Y_I) < 2 * dx  # the interface's particles (two layers each side)
    contact = band & ((x0[:, 0] < 3 * dx) | (x0[:, 0] > 1.0 - 3 * dx))  # ... next to the side walls
    centre = band & (np.abs(x0[:, 0] - 0.5) < 0.2)
    drift = x[-1, :, 1] - x0[:, 1]
    return dict(stopped=s.stopped, steps=s.n_steps, cpu=cpu, vmax=float(speed.max()), t_vmax=float(t[k]),
                where=tuple(float(c) for c in np.round(x[k, j], 3)), mean_end=float(np.mean(speed[-1])),
                contact_vmax=float(speed[:, contact].max()), centre_vmax=float(speed[:, centre].max()),
                contact_drift=float(np.mean(np.abs(drift[contact]))), centre_drift=float(np.mean(np.abs(drift[centre]))))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--t-end", type=float, default=1.0)
    ap.add_argument("--res", type=float, default=10.0, help="r0 / dx of hysing_tc1 (dx = 0.25 / res)")
    a = ap.parse_args(argv)
    u = np.sqrt(0.98 * 0.5)  # TC1's velocity scale sqrt(g 2 r0)
    rows = []
    for rho_l, mu_l in ((100.0, 1.0), (1.0, 0.1)):
        for per_phase in (True, False):
            r = run_one(rho_l, mu_l, a.res, per_phase, a.t_end)
            rows.append([f"1000:{rho_l:g}", "per phase" if per_phase else "all phases together",
                         r["steps"], r["cpu"], r["contact_vmax"] / u, r["centre_vmax"] / u,
                         1e3 * r["contact_drift"], 1e3 * r["centre_drift"], r["vmax"] / u, r["t_vmax"],
                         str(r["where"]), r["mean_end"] / u, r["stopped"] or "-"])
            print(rows[-1], flush=True)
    text = (f"Two-layer tank at rest (hysing_tc1's box, r0/dx = {a.res:g}, dx = {0.25 / a.res:g}), liquid below "
            f"y = 1, t = 0..{a.t_end:g}; u = sqrt(2 g r0) = {u:.3f} m/s; the exact solution is rest. "
            + "Interface particles: those starting within 2 dx of y = 1; at the contact line: within 3 dx of a "
              "side wall; centre: |x - 0.5| < 0.2. Drift: mean |y(t_end) - y(0)| of those particles [mm]. "
              "Speeds / u.\n\n"
            + md_table(["density ratio", "wall state", "steps", "CPU s", "contact line: max speed",
                        "centre: max speed", "contact line: drift mm", "centre: drift mm", "whole tank: max speed",
                        "at t", "at (x, y)", "mean speed at the end", "stopped"], rows))
    path = os.path.join(ROOT, "docs", "tables", "stratified_walls.md")
    with open(path, "w") as f:
        f.write("<!-- written by `python experiments/stratified_walls.py`; do not edit by hand -->\n" + text
                + f"\n\nCommand: `taskset -c 1 python experiments/stratified_walls.py --t-end {a.t_end:g} "
                  f"--res {a.res:g}`.\n")
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
