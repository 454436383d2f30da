"""Start-up plane Couette flow (Morris, Fox & Zhu 1997) at a coarse size against the series solution.

Tolerance: the target of issue 12, max |u - u_series| <= 1 % of the plate speed v0 at every reference
time. Measured at dx = L/16 (adaptive dt, float32, frames every 0.0075 s), default (Laplacian-corrected)
viscous operator: max 0.42 % / 0.24 % / 0.12 % of v0 at t = 0.0225 / 0.045 / 0.1125 s (the discretisation of
the steep early profile under the plate); the plain Morris operator: 0.74 % / 0.56 % / 0.43 % (its 1.35 % low
lattice viscosity at h = 1.23 dx), so the correction must halve the error or better at t >= 0.045 s (measured
2.3x / 3.6x; 1.75x at the first time, where the early profile's discretisation dominates: not asserted there);
finer runs: docs/validation.md (``experiments/validate_couette.py``).
Negative control: viscosity x 1.2 (measured: max 3.73 % / 3.86 % / 3.80 % of v0) must fail it.
"""

from __future__ import annotations

import h5py
import numpy as np
from conftest import needs_reference, run_quiet

import jsph

#: dx = L/16 to t = 0.1125 s, frames every 0.0075 s (a frame on each of 0.0225, 0.045, 0.1125 s)
COUETTE = {"n": 16, "t_end": 0.1125, "frames": 15, "tol": 0.01}
TIMES = (0.0225, 0.045, 0.1125)


def _run(outdir, viscosity_factor=1.0, **options):
    from jsph.scenes.couette import L

    scene = jsph.make_scene("couette", dx=L / COUETTE["n"], t_end=COUETTE["t_end"], **options)
    if viscosity_factor != 1.0:
        scene = scene.with_params(viscosity=scene.params.viscosity * viscosity_factor)
    s = run_quiet(scene, outdir, n_frames=COUETTE["frames"])
    assert s.stopped is None
    return scene, s


def _max_errors(v):
    return [v[f"u_max_error_over_v0_t{t:g}"] for t in TIMES]


@needs_reference
def test_couette_startup_matches_series(tmp_path):
    from jsph.scenes.couette import V0

    scene, s = _run(str(tmp_path))
    v = s.validation
    print("\nCouette dx=L/16:", v)
    for t in TIMES:  # the frames land on the reference times (float32 times)
        assert abs(v[f"t_frame_t{t:g}"] - t) < 1e-6, v
    errors = _max_errors(v)
    assert max(errors) < COUETTE["tol"], v
    assert all(v[f"u_rms_error_over_v0_t{t:g}"] < e for t, e in zip(TIMES, errors))
    # the top plate (block "obstacle0") slides at v0 and stays in place; the bottom plate is at rest
    plate, tank = scene.scheme.layout.block("obstacle0").rows, scene.scheme.layout.block("tank").rows
    with h5py.File(s.h5_path, "r") as f:
        x, u = f["particles/position"][-1], f["particles/velocity"][-1]
    np.testing.assert_allclose(u[plate, 0], V0, rtol=1e-6)
    np.testing.assert_array_equal(x[plate], np.asarray(scene.particles.position)[plate])
    assert np.all(u[tank] == 0.0)
    # negative control: viscosity x 1.2 fails the same tolerance
    _, broken = _run(str(tmp_path / "broken"), 1.2)
    print("Couette dx=L/16, viscosity x1.2:", broken.validation)
    assert max(_max_errors(broken.validation)) > COUETTE["tol"], broken.validation
    # the plain Morris operator lags by its lattice viscosity: the correction halves the error or better
    _, plain = _run(str(tmp_path / "plain"), viscous_correction=False)
    print("Couette dx=L/16, plain Morris operator:", plain.validation)
    for e, p in zip(errors[1:], _max_errors(plain.validation)[1:]):
        assert 2 * e < p, (errors, _max_errors(plain.validation))


@needs_reference
def test_couette_series_matches_reference_csv():
    """The scene's series (terms until they drop below 1e-17) against the reference CSV (20000 terms)."""
    from jsph.reference import read
    from jsph.scenes.couette import REFERENCE, V0, series

    ref = read(REFERENCE)
    fin = np.isfinite(ref["t_s"])
    times = np.unique(ref["t_s"][fin])
    assert len(times) == 5
    for t in times:
        sel = fin & (ref["t_s"] == t)
        err = float(np.max(np.abs(series(ref["y_m"][sel], t) - ref["u_m_per_s"][sel])))
        assert err / V0 < 1e-6, (t, err / V0)
    # boundary values: u = 0 on the fixed plate, v0 on the moving one; at rest inside at t = 0 (a sign error
    # would give 2 v0 y / L): the 2000-term sine series of y / L is off by ~ 1 / (2000 pi (1 - y / L)) there,
    # 1.6e-3 at y = 0.9 L
    np.testing.assert_allclose(series(np.array([0.0, 1e-3]), 0.05), [0.0, V0], rtol=0, atol=1e-12 * V0)
    assert np.max(np.abs(series(np.linspace(0.1e-3, 0.9e-3, 9), 0.0))) < 2e-3 * V0
