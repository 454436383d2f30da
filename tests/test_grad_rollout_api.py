"""jsph.rollout: errors are data under jit and raise clearly when the call is not traced."""

import equinox as eqx
import jax
import numpy as np
import pytest

import jsph
from jsph.run.flags import RolloutError

FAST_COMPILE = {"xla_backend_optimization_level": 0}


@pytest.fixture(scope="module")
def scene():
    return jsph.make_scene("taylor_green", dx=1 / 10, dtype="float64")


def test_overflow_and_blowup_are_flags_under_jit_and_errors_outside(scene):
    small = {"capacity_h_ratio": 1.0, "neighbor_slack": 1.0, "compiler_options": FAST_COMPILE}  # too small for 1.23
    out = jax.jit(lambda p: jsph.rollout(scene, p, 6, **small), compiler_options=FAST_COMPILE)(scene.params)
    assert int(out.overflow) != 0  # returned, not raised
    with pytest.raises(RolloutError, match=r"neighbour list full .*allocated for h_ratio <= 1"):
        jsph.rollout(scene, scene.params, 6, **small)
    # the fixed step: a 200x velocity must blow up (the adaptive step would shrink dt with the speed)
    ok = {"compiler_options": FAST_COMPILE, "time_step": jsph.FixedStep(scene.dt)}
    fast = eqx.tree_at(lambda p: p.velocity, scene.particles, 200.0 * scene.particles.velocity)
    out = jsph.rollout(scene, scene.params, 6, particles=fast, raise_on_error=False, **ok)
    assert int(out.bad) != 0 and int(out.first_bad_step) >= 1
    with pytest.raises(RolloutError, match=r"blow-up at step \d+ \(t = "):
        jsph.rollout(scene, scene.params, 6, particles=fast, **ok)
    good = jsph.rollout(scene, scene.params, 6, **ok)
    assert bool(good.ok) and good.info.kinetic_energy.shape == (6,)
    np.testing.assert_allclose(float(good.final.time), 6 * scene.dt, rtol=1e-12)
    with pytest.raises(ValueError, match="particles.position: expected shape"):
        jsph.rollout(scene, scene.params, 6, particles=eqx.tree_at(lambda p: p.position, scene.particles,
                                                                   scene.particles.position[:, :1]), **ok)


@pytest.mark.parametrize("name,opts", [("taylor_green", {"dx": 0.05}), ("dam_break", {"dx": 0.05715 / 6}),
                                       ("poiseuille", {"dx": 5e-5, "length": 0.5}), ("hydrostatic", {"dx": 0.1}),
                                       ("dam_break_3d", {"dx": 0.1})])
@pytest.mark.parametrize("h_ratio", [1.0, 1.3, 2.0])
def test_any_concrete_h_ratio_just_works(name, opts, h_ratio):
    """Concrete params allocate neighbour capacity for themselves: no overflow for h/dx in [1, 2]
    (the scene was built for 1.23; the issue's case: taylor_green dx = 0.05 with h_ratio = 1.3). Poiseuille's
    periodic channel is made 10 dx long: minimum image needs a period > 2 (2 h + skin) at h = 2 dx."""
    scene = jsph.make_scene(name, **opts)
    params = scene.with_params(h_ratio=h_ratio).params
    out = jsph.rollout(scene, params, 3, compiler_options=FAST_COMPILE)
    assert bool(out.ok)
    assert np.allclose(np.asarray(out.final.h)[: scene.scheme.n_fluid] / np.asarray(scene.particles.spacing)
                       [: scene.scheme.n_fluid], h_ratio, rtol=1e-5) or scene.options["h_mode"] != "fixed"
