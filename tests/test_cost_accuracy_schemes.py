"""The pure helpers of experiments/cost_accuracy_schemes.py (no simulation)."""

from __future__ import annotations

import math
import os
import sys

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "experiments"))

import cost_accuracy_schemes as cas  # noqa: E402


def test_hydro_errors_exact_profile_is_zero_and_offset_is_seen():
    y = np.linspace(0.0, 1.0, 101)
    p = cas.RHO0 * cas.G * (1.0 - y)
    rms, mx = cas.hydro_errors(y, p, 0.01)
    assert rms == 0.0 and mx == 0.0
    rms, mx = cas.hydro_errors(y, p + 0.01 * cas.RHO0 * cas.G, 0.01)  # +1 % of rho0 g H everywhere
    assert math.isclose(rms, 0.01, rel_tol=1e-9) and math.isclose(mx, 0.01, rel_tol=1e-9)


def test_peak_and_smooth():
    t = np.linspace(0.0, 5.0, 501)
    p = np.where(np.abs(t - 2.5) < 1e-9, 10.0, 1.0)  # one-sample spike on a plateau
    pk, tp, after = cas.peak(t, p, window=(1.5, 3.5))
    assert pk == 10.0 and math.isclose(tp, 2.5) and after == 1.0
    ps = cas.smooth(t, p, 0.05)  # 5 or 6 samples in the window: the spike is spread
    assert ps.max() < 3.0 and math.isclose(ps[0], 1.0)
    assert cas.peak(t, p, window=(3.0, 3.5))[0] == 1.0  # outside the window: not seen


def test_matched_ratio_columns():
    rows = [{"measure": "front", "model": "old uniform", "n": n, "cpu_step": c, "error": e, "stopped": ""}
            for n, c, e in ((10, 1.0, 0.1), (20, 10.0, 0.01))]
    rows.append({"measure": "front", "model": "new uniform", "n": 10, "cpu_step": 2.0, "error": math.sqrt(0.1 * 0.01),
                 "stopped": ""})
    cas.add_ratios(rows)
    # E = sqrt(0.1 * 0.01): halfway (log) between the old points, so the old cost there is sqrt(1 * 10)
    assert math.isclose(rows[2]["cpu_ratio_vs_old_uniform"], 2.0 / math.sqrt(10.0), rel_tol=1e-9)
    assert math.isnan(rows[0]["cpu_ratio_vs_old_uniform"])
