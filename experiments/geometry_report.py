"""Graded dam-break column: particle counts vs uniform and initial SPH density error (issue 4)."""
import time
import numpy as np
from scipy.spatial import cKDTree
import jsph.geometry as geo

a = 1.0                      # column a x 2a (width x height), tank walls are the lead's
lo, hi = [0.0, 0.0], [a, 2 * a]
rho0, g = 1000.0, 9.81
c0 = 10 * np.sqrt(g * 2 * a)
roi = geo.BoxSurface(faces=("+x", "+y"))   # free surface: top and front faces (incl. the toe corner)

def nb_max(x, s):
    p = cKDTree(x).query_pairs(1.5 * s.max(), output_type="ndarray")
    r = np.linalg.norm(x[p[:, 0]] - x[p[:, 1]], axis=1)
    p = p[r < 0.75 * (s[p[:, 0]] + s[p[:, 1]])]
    q = np.maximum(s[p[:, 0]] / s[p[:, 1]], s[p[:, 1]] / s[p[:, 0]])
    return q.max(), np.quantile(q, 0.99)

print("| dx_min | growth | smooth | ratio | N | N/N_uniform | max nb ratio (q99) | min sep | density err rho0-mass max / rms | hydrostatic-mass max / rms | t_fill |")
print("|---|---|---|---|---|---|---|---|---|---|---|")
for n in (100, 200):
    dx = a / n
    for growth, smooth in ((1.1, 0.0), (1.05, 0.0), (1.1, 6.0)):
        if n == 200 and (growth, smooth) != (1.1, 0.0):
            continue
        n_uni = None
        for ratio in (1.0, 2.0, 5.0, 10.0):
            t0 = time.perf_counter()
            x, s = geo.graded_fill(lo, hi, dx_min=dx, ratio=ratio, roi=roi, growth=growth, smooth=smooth)
            t_fill = time.perf_counter() - t0
            n_uni = n_uni or len(x)
            e = geo.summation_density_error(x, s, lo=lo, hi=hi)
            rho_h = geo.hydrostatic_density(x, free_surface_y=2 * a, rho0=rho0, c0=c0, g=g)
            eh = geo.summation_density_error(x, s, lo=lo, hi=hi, rho_ref=rho_h)
            dd, ii = cKDTree(x).query(x, k=2)
            sep = np.min(dd[:, 1] / np.minimum(s, s[ii[:, 1]]))
            qm, q99 = nb_max(x, s)
            print(f"| a/{n} | {growth} | {smooth:g} | {ratio:g} | {len(x)} | {len(x)/n_uni:.3f} | {qm:.3f} ({q99:.3f}) | "
                  f"{sep:.3f} | {e.max_abs:.2e} / {e.rms:.2e} | {eh.max_abs:.2e} / {eh.rms:.2e} | {t_fill*1e3:.0f} ms |")
# the toe alone (point ROI at the bottom front corner), for comparison
print()
print("| ROI | ratio | N | N/N_uniform | density err max / rms |")
print("|---|---|---|---|---|")
for name, r in (("Point((a, 0)) toe only", geo.Point((a, 0.0))), ("Plane(1, 2a) top only", geo.Plane(1, 2 * a))):
    for ratio in (2.0, 5.0, 10.0):
        x, s = geo.graded_fill(lo, hi, dx_min=a / 100, ratio=ratio, roi=r)
        e = geo.summation_density_error(x, s, lo=lo, hi=hi)
        print(f"| {name} | {ratio:g} | {len(x)} | {len(x)/20000:.3f} | {e.max_abs:.2e} / {e.rms:.2e} |")
# lattice references
for dim, dx in ((2, 0.01), (3, 0.04)):
    x = geo.lattice([0] * dim, [1] * dim, dx)
    e = geo.summation_density_error(x, dx, lo=[0] * dim, hi=[1] * dim, periodic=[True] * dim)
    print(f"lattice {dim}D h=1.23dx: max {e.max_abs:.2e}")
t0 = time.perf_counter(); x, s = geo.graded_fill([0, 0], [1, 2], dx_min=0.0007, ratio=2.0, roi=roi, growth=1.05)
print(f"graded_fill {len(x)} particles: {time.perf_counter() - t0:.2f} s")
