"""Quiet start (``jsph.run.settle``, ``scheme.stages.VelocityDamping``): a scene at rest starts in balance.

* the hydrostatic tank at its defaults (quiet start and the kernel-gradient corrected pressure term), dx = H/12:
  over the first 0.15 s (the former start's transient peaks at ~0.06 s, two acoustic periods 4 H / c0 = 0.09 s
  fit in), in every one of 16 frames, the interior RMS pressure error against rho0 g (H - y) stays below 0.5 %
  of rho0 g H (the issue's target; measured 0.15 %, the compressibility of the model fluid) and the worst
  particle below 1 % (measured 0.77 %, in the bottom row; 0.46 % at H/20). Negative control: the former scene
  (``quiet_start=false gradient_correction=false``: the Tait state of p = rho0 g (H - y), uncorrected gradient)
  must FAIL both bounds (measured 1.53 % / 3.03 %);
* the relaxation touches only the fluid rows' position / density / pressure / h and leaves them at rest;
* one-line errors for a bad rate, duration or relaxing scene.
"""

from __future__ import annotations

import dataclasses

import equinox as eqx
import numpy as np
import pytest

import jsph
from jsph.run.settle import settle

H, G, RHO0 = 1.0, 9.81, 1000.0
DX, T, FRAMES = 1 / 12, 0.15, 15
BOUND = 0.005  # the "within 0.5 % from the first step" (interior RMS)
BOUND_MAX = 0.01  # worst particle: 0.77 % measured at this coarse dx (0.46 % at H/20: the bottom row converges)


def _worst(scene) -> tuple[float, float]:
    """(worst interior RMS, worst max over all fluid particles) of (p - rho0 g (H - y)) / (rho0 g H) in 16 frames."""
    every = max(1, int(np.ceil(T / scene.dt / FRAMES)))
    out = jsph.rollout(scene, n_steps=every * FRAMES, save_every=every)
    nf = scene.scheme.n_fluid
    y = np.asarray(out.frames.position[:, :nf, 1], np.float64)
    p = np.asarray(out.frames.pressure[:, :nf], np.float64)
    err = (p - RHO0 * G * (H - y)) / (RHO0 * G * H)
    inner = (y > 3 * DX) & (y < H - 3 * DX)
    return max(float(np.sqrt(np.mean(e[i] ** 2))) for e, i in zip(err, inner)), float(np.abs(err).max())


def test_quiet_start_stays_in_balance():
    default = jsph.make_scene("hydrostatic", dx=DX, time_step="fixed")
    former = jsph.make_scene("hydrostatic", dx=DX, time_step="fixed", quiet_start=False, gradient_correction=False)
    w_default, w_former = _worst(default), _worst(former)
    print(f"\nworst interior RMS / worst particle over {T} s: default {w_default[0]:.4%} / {w_default[1]:.4%}, "
          f"former {w_former[0]:.4%} / {w_former[1]:.4%}")
    assert w_default[0] < BOUND and w_default[1] < BOUND_MAX
    assert w_former[0] > BOUND and w_former[1] > BOUND_MAX  # negative control: the test can fail


def test_settle_changes_only_the_fluid_state():
    former = jsph.make_scene("hydrostatic", dx=DX, quiet_start=False)
    quiet = settle(former)
    a, b, nf = former.particles, quiet.particles, former.scheme.n_fluid
    for name in ("mass", "spacing", "material", "kind"):
        assert np.array_equal(np.asarray(getattr(a, name)), np.asarray(getattr(b, name))), name
    for name in ("position", "density", "pressure", "velocity"):
        assert np.array_equal(np.asarray(getattr(a, name))[nf:], np.asarray(getattr(b, name))[nf:]), name
    assert np.all(np.asarray(b.velocity) == 0.0)
    moved = np.abs(np.asarray(b.position - a.position)[:nf]).max()
    assert 0 < moved < 0.05 * DX  # it relaxes (compresses by ~0.25 % of H), it does not rearrange
    assert quiet.dt == former.dt and quiet.scheme is former.scheme


@pytest.mark.parametrize("kw, message", [
    ({"rate": -1.0}, "rate: the damping rate must be finite and > 0"),
    ({"rate": 1e9}, "rate: 1e+09 1/s is too high"),
    ({"duration": 0.0}, "duration: the relaxation time must be finite and > 0"),
])
def test_settle_bad_arguments(kw, message):
    scene = jsph.make_scene("hydrostatic", dx=0.1, quiet_start=False)
    with pytest.raises(ValueError, match=message.replace("+", r"\+")):
        settle(scene, **kw)


def test_settle_like_needs_the_same_fluid_rows():
    a = jsph.make_scene("hydrostatic", dx=0.1, quiet_start=False)
    b = jsph.make_scene("hydrostatic", dx=0.1 / 1.5, quiet_start=False)
    with pytest.raises(ValueError, match="like: the relaxing scene has"):
        settle(a, like=b)
    moved = eqx.tree_at(lambda q: q.position, a.particles, a.particles.position + 1e-3)
    shifted = dataclasses.replace(a, particles=moved)
    with pytest.raises(ValueError, match="like: the relaxing scene's fluid starts elsewhere"):
        settle(a, like=shifted)


def test_settle_needs_a_scene_at_rest():
    """Prescribed wall motions (the Couette plate) or a moving fluid (Taylor-Green) are refused in one line: the
    relaxation would shear or stir the fluid and copy back a state that does not belong to the scene's t = 0."""
    with pytest.raises(ValueError, match="scene: settle needs still walls, 'couette'"):
        settle(jsph.make_scene("couette", dx=1e-4))
    with pytest.raises(ValueError, match="scene: settle needs a fluid at rest, 'taylor_green'"):
        settle(jsph.make_scene("taylor_green", dx=0.1))
