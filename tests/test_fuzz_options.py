"""Random option dictionaries per scene: run 3 steps cleanly or raise the validation error (issue 15, item 7).

Hypothesis draws 1-3 of a scene's own and common options, each either a plausible value (the
default scaled by 0.5..2, a valid choice) or a hostile one (inf, nan, negative, zero, huge, a
wrong type, a random word). The scene is built at a coarse dx (a few hundred particles) and rolled
out for 3 steps. Allowed outcomes: the rollout finishes with finite positions, or a ``ValueError``
with a ONE-line message (``jsph.checks.ValidationError`` or a scene's range check). Anything else
-- a traceback from inside jsph or JAX, a NaN state accepted silently -- fails.
"""

from __future__ import annotations

import math
import os

import numpy as np
import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

import jsph
from jsph.scenes import scene_options

#: a coarse spacing per scene (the scene's minimum particles across its length, or a bit more)
COARSE = {"dam_break": 0.05715 / 7, "hydrostatic": 1 / 9, "poiseuille": 1e-3 / 8, "taylor_green": 1 / 10,
          "dam_break_3d": 0.55 / 5}
#: options that change the cost more than the meaning (left at their defaults here)
FIXED = {"dx", "t_end", "dtype", "graded", "h_ratio_coarse"}
#: examples per scene (each built scene compiles a 3-step rollout, ~5 s; JSPH_FUZZ_EXAMPLES=50 for a long hunt)
EXAMPLES = int(os.environ.get("JSPH_FUZZ_EXAMPLES", "6"))
HOSTILE_FLOATS = [math.inf, -math.inf, math.nan, -1.0, 0.0, 1e300, -1e-300, 1e-300]
CHOICES = {"kernel": ["cubic", "wendland", "quintic"], "h_mode": ["constant", "fixed", "adaptive"],
           "h_average": ["mean", "kernel"], "nnps": ["all_pairs", "linked_list", "improved_linked_list", "adt"],
           "time_step": ["adaptive", "fixed"], "fine_faces": ["all", "+x", "+x,-y", "-x,+y"]}


def _value(name, opt):
    if opt.type is bool:
        return st.one_of(st.booleans(), st.sampled_from(["yes", "no", "maybe", 3]))
    if opt.type is str:
        good = CHOICES.get(name, [opt.default])
        return st.one_of(st.sampled_from(good), st.text(min_size=0, max_size=6), st.just(1.5))
    if opt.type is int:
        return st.one_of(st.integers(-3, 3 * max(1, abs(opt.default))), st.just(1.5), st.just("x"))
    d = float(opt.default) if opt.default else 1.0
    plausible = st.floats(0.5, 2.0).map(lambda f: d * f)
    return st.one_of(plausible, plausible, st.sampled_from(HOSTILE_FLOATS), st.just("abc"), st.just([d]))


def _options(scene):
    spec = {k: o for k, o in scene_options(scene).items() if k not in FIXED}
    names = sorted(spec)
    return st.lists(st.sampled_from(names), min_size=1, max_size=3, unique=True).flatmap(
        lambda ks: st.fixed_dictionaries({k: _value(k, spec[k]) for k in ks}))


def _coarse(scene, opts):
    return {"dx": COARSE[scene]}


def _check_outcome(scene, opts):
    try:
        s = jsph.make_scene(scene, **_coarse(scene, opts), **opts)
    except ValueError as e:  # the validation error: one line that names an option
        msg = str(e)
        assert "\n" not in msg.strip(), msg
        assert any(k in msg for k in (*opts, "dx", "memory")), f"{opts}: message names no option: {msg}"
        return "refused"
    try:
        out = jsph.rollout(s, n_steps=3)
    except ValueError as e:  # RolloutError / a check at rollout time: still a clean one-line error
        assert "\n" not in str(e).strip(), str(e)
        print("refused at rollout:", opts, str(e)[:300])
        return "refused at rollout"
    x = np.asarray(out.final.position)
    assert np.all(np.isfinite(x)), f"{opts}: non-finite positions after 3 steps"
    return "ran"


def _valid_example(scene):
    """An option set that must run: alpha = 0.1 where the scene has it (with the scheme that reads it: the
    dam break's Riemann default refuses alpha), else a larger neighbour skin."""
    spec = scene_options(scene)
    if "alpha" not in spec:
        return {"skin": 0.5}
    return {"alpha": 0.1, **({"scheme": "standard"} if "scheme" in spec else {})}


@pytest.mark.parametrize("scene", sorted(COARSE))
def test_random_options_run_or_refuse(scene):
    outcomes = []

    @settings(max_examples=EXAMPLES, deadline=None, derandomize=True, database=None,
              suppress_health_check=list(HealthCheck))
    @given(_options(scene))
    @example(_valid_example(scene))  # a valid one always runs
    def check(opts):
        outcomes.append(_check_outcome(scene, opts))

    check()
    print(scene, {k: outcomes.count(k) for k in set(outcomes)})
    assert "refused" in outcomes and "ran" in outcomes  # both paths were taken
