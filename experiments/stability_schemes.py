"""Where the former schemes fail and the consistent shift holds: a stability map over schemes.

    taskset -c 1 python experiments/stability_schemes.py          # ~6 min CPU
    python experiments/stability_schemes.py --reuse                # the table from the last runs

Taylor-Green vortex (periodic, dx = 1/25, t = 3, Re = 100 and 1000) with
  * no shift, p_b = 0           (the plain WCSPH: negative pressure in the vortex cores, tensile instability),
  * no shift, p_b = rho U^2      (the classic cure: a background pressure, no shift),
  * former: plain shift, p_b = rho U^2, no delta-SPH (the scene's scheme before session 8),
  * consistent shift, p_b = 0, delta-SPH 0.1 (the scene default of sessions 8-15),
  * no shift with the difference-form pressure gradient (exact for a uniform pressure, no repulsion of its own),
  * the consistent shift with the difference form and the corrected viscosity (the default since session 16);
dam break (Martin & Moyce, dx = a/15, T <= 3.2) with
  * the standard scheme (delta-SPH + artificial viscosity), no shift (the scene default before session 17),
  * the Riemann-based scheme (Zhang, Hu & Adams 2017; the scene default since session 17), no shift,
  * the consistent shift WITHOUT the free-surface rule (du at the surface points out of the fluid),
  * the consistent shift with the delta+-SPH free-surface rule (``physics/free_surface.py``).
Measured: whether the run ends (a blow-up flag stops it: "blew up at t"), the particle disorder at the end
(std over fluid particles of the nearest-neighbour distance / dx; 0 on a lattice, ~0.1 for a well-shifted
flow), the density noise (rms of rho_i minus its Shepard average, / rho0), and the accuracy: TGV the mode
amplitude's error against exp(-8 pi^2 t / Re) at the end and the decay rate fitted to log A over the run, dam break the mean signed front lead against the
primary Martin & Moyce digitisation for T <= 3 and the fluid's height-weighted spread (mean nearest-neighbour
distance / dx: > 1 when the fluid swells). Writes docs/tables/validation_stability_schemes.md.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys

import numpy as np
import validate_lib as vl

from jsph.scenes.taylor_green import FORMER_SCHEME, PREVIOUS_DEFAULT as SYM  # noqa: E402  (options only)
TGV = {
    "no shift, p_b = 0": {"shifting": False, "background_pressure": 0.0, "delta": 0.1, **SYM},
    "no shift, p_b = rho U^2": {"shifting": False, "background_pressure": 1.0, "delta": 0.1, **SYM},
    "former: plain shift, p_b = rho U^2, no delta": FORMER_SCHEME,
    "consistent shift, p_b = 0, delta 0.1 (sessions 8-15)": SYM,
    "no shift, difference-form pressure": {"shifting": False},
    "consistent shift + difference-form pressure + corrected viscosity (default)": {},
}
DAM = ("no shift (standard scheme)", "Riemann scheme, no shift (default)", "consistent shift, no free-surface rule",
       "consistent shift + free-surface rule")
A = 0.05715


def _dam_scene(name: str, n: int):
    import equinox as eqx

    import jsph
    from jsph.physics import ArtificialViscosity, Continuity, DensityDiffusion, PressureGradient
    from jsph.physics.ale import ale_shifting_terms
    from jsph.scheme import wcsph_stages

    scene = jsph.make_scene("dam_break", dx=A / n, scheme="riemann" if name.startswith("Riemann") else "standard")
    if name.startswith("consistent"):
        rule = "+ free-surface rule" in name
        terms = (Continuity(), DensityDiffusion(), PressureGradient(), ArtificialViscosity(),
                 *ale_shifting_terms(free_surface=rule))
        scene = dataclasses.replace(scene, scheme=eqx.tree_at(lambda s: s.stages, scene.scheme, wcsph_stages(terms)))
        scene = scene.with_params(shifting=0.1)  # Ma = U_ref / c0 = 1 / c0_factor
    return scene


def _nearest(x, box=None):
    from scipy.spatial import cKDTree

    tree = cKDTree(x, boxsize=box)
    d, _ = tree.query(x, k=2)
    return d[:, 1]


def _noise(x, rho, m, h, rho0, box=None):
    """rms of (rho_i - Shepard average of rho) / rho0 with the cubic spline (host, float64)."""
    from scipy.spatial import cKDTree

    tree = cKDTree(x, boxsize=box)
    out = np.empty(len(x))
    vol = m / rho
    for i, js in enumerate(tree.query_ball_point(x, 2 * h.max())):
        js = np.asarray(js)
        dxy = x[js] - x[i]
        if box is not None:
            dxy -= box * np.round(dxy / box)
        q = np.linalg.norm(dxy, axis=1) / h[i]
        w = np.where(q < 1, 1 - 1.5 * q**2 + 0.75 * q**3, np.where(q < 2, 0.25 * (2 - q) ** 3, 0.0))
        out[i] = rho[i] - np.sum(vol[js] * rho[js] * w) / np.sum(vol[js] * w)
    return float(np.sqrt(np.mean((out / rho0) ** 2)))


def _frame(path, nf):
    from jsph.io.hdf5 import read_frame

    fr = read_frame(path, -1)
    return (np.asarray(fr["position"][:nf], np.float64), np.asarray(fr["density"][:nf], np.float64),
            np.asarray(fr["mass"][:nf], np.float64), np.asarray(fr["h"][:nf], np.float64), float(fr["time"]))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--reuse", action="store_true")
    args = ap.parse_args(argv)
    import jsph
    from jsph.io.hdf5 import read_diagnostics
    from jsph.scenes.dam_break import surge_front_error
    from jsph.scenes.taylor_green import decay_errors

    def run(scene, tag):
        if args.reuse:
            return vl.previous_run(scene, "stability_schemes", tag)
        return vl.run(scene, "stability_schemes", tag, n_frames=30)

    rows = []
    for re in (100.0, 1000.0):
        for name, opts in TGV.items():
            dx, t_end = 1 / 25, 3.0
            scene = jsph.make_scene("taylor_green", dx=dx, t_end=t_end, re=re, **opts)
            tag = f"tgv_re{re:g}_" + "".join(c if c.isalnum() else "_" for c in name)[:40]
            s = run(scene, tag)
            nf = scene.scheme.n_fluid
            x, rho, m, h, t = _frame(s.h5_path, nf)
            diag = read_diagnostics(s.h5_path)
            ev = decay_errors(diag, re)
            ends = "to the end" if abs(t - t_end) < 1e-6 else f"stopped at t = {t:.3g}"
            rate = (f"decay rate err {ev['decay_rate_rel_error']:.1%}" if np.all(np.asarray(diag["amplitude"]) > 0)
                    else "A changes sign (no decay rate)")
            rows.append([f"Taylor-Green Re {re:g}", name, ends, f"{np.std(_nearest(x, 1.0) / dx):.3f}",
                         f"{_noise(x, rho, m, h, 1.0, 1.0):.2e}",
                         f"A err {ev['amplitude_rel_error_final']:.1%} at t = {t:.2g}, {rate}"])
            print(" | ".join(rows[-1]), flush=True)
    for name in DAM:
        n = 15
        scene = _dam_scene(name, n)
        tag = "dam_" + "".join(c if c.isalnum() else "_" for c in name)[:40]
        s = run(scene, tag)
        nf = scene.scheme.n_fluid
        x, rho, m, h, t = _frame(s.h5_path, nf)
        d = read_diagnostics(s.h5_path)
        e = surge_front_error(d["T"], d["front_Z_over_a"], t_max=3.0)
        dnn = _nearest(x) / (A / n)
        ends = "to the end" if abs(t - scene.t_end) < 1e-6 else f"stopped at t = {t:.3g}"
        rows.append(["dam break a/15", name, ends, f"{np.std(dnn):.3f}", f"{_noise(x, rho, m, h, 1000.0):.2e}",
                     f"front lead {e['front_mean_signed_rel_error']:+.1%}, mean d_nn/dx {dnn.mean():.3f}"])
        print(" | ".join(rows[-1]), flush=True)
    header = ["flow", "scheme", "run", "disorder std(d_nn/dx) at the end", "density noise / rho0", "accuracy"]
    text = "\n".join(["### Stability over schemes: where the former schemes fail", "",
                      "Taylor-Green dx = 1/25 to t = 3 (mode amplitude error at the last frame: t = 3 unless the "
                      "run stopped); dam break dx = a/15 to T = 3.2 (front lead for T <= 3; mean "
                      "nearest-neighbour distance over dx, 1 for a packed "
                      "fluid, > 1 when it swells). Last frame.", "", vl.md_table(header, rows)])
    vl.write_table("stability_schemes", text, "python experiments/stability_schemes.py "
                   + " ".join(argv if argv is not None else sys.argv[1:]))


if __name__ == "__main__":
    main()
