"""Fingerprints of 40-step rollouts of the built-in scenes (sha256 of position/velocity/density/pressure).

Run in two checkouts (e.g. ``PYTHONPATH=<worktree of the old commit> python experiments/rollout_fingerprints.py``)
and diff the output: equal lines mean bit-identical physics. ``--fixed`` uses the fixed time step.
"""
import hashlib
import sys

import numpy as np

import jsph

EXTRA = {"time_step": "fixed"} if "--fixed" in sys.argv else {}
for name, kw in [("dam_break", {}), ("taylor_green", {}), ("poiseuille", {}), ("hydrostatic", {}),
                 ("dam_break", {"graded": 3.0}), ("dam_break_3d", {"dx": 0.1}), ("wedge_drop", {"dx": 0.02}),
                 ("wedge_asymmetric", {"dx": 0.02}), ("capsule_3d", {"dx": 0.6})]:
    sc = jsph.make_scene(name, **EXTRA, **kw)
    r = jsph.rollout(sc, sc.params, 40)
    f = r.final
    data = b"".join(np.asarray(getattr(f, k)).tobytes() for k in ("position", "velocity", "density", "pressure"))
    h = hashlib.sha256(data).hexdigest()[:16]
    print(name, kw, h)
