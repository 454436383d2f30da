"""Particle generators in jsph.geometry: tiling, separation, grading, seed models, density init."""

import numpy as np
import pytest

from jsph import geometry as geo


# ---------------------------------------------------------------- seed NNPS models (Shi et al. 2017)
@pytest.mark.parametrize("model", [1, 2])
def test_seed_models_size_and_dx_range(model):
    ratio, dx_min = geo.SEED_MODELS[model]
    pos, dx = geo.seed_nnps_model(ratio)
    assert pos.shape == (300 * 300, 2) and dx.shape == (300 * 300,)
    np.testing.assert_allclose([dx.min(), dx.max()], [dx_min, ratio * dx_min], rtol=1e-12)
    # cells tile the box [0, L]^2 exactly
    L = pos.max(axis=0) + 0.5 * ratio * dx_min
    np.testing.assert_allclose(np.sum(dx**2), np.prod(L), rtol=1e-12)


def test_seed_model_3d_and_explicit_dx_min():
    pos, dx = geo.seed_nnps_model(5.0, n_side=20, dx_min=0.01, dim=3)
    assert pos.shape == (8000, 3)
    np.testing.assert_allclose([dx.min(), dx.max()], [0.01, 0.05], rtol=1e-12)
    w = geo._seed_models.graded_widths(20, 0.01, 5.0)
    np.testing.assert_allclose(np.sum(dx**3), w.sum() ** 3, rtol=1e-12)
    assert np.all(np.diff(np.unique(pos[:, 0])) > 0)


def test_seed_model_ratio_one_is_uniform_lattice():
    pos, dx = geo.seed_nnps_model(1.0, n_side=10, dx_min=0.1)
    np.testing.assert_allclose(pos, geo.lattice([0, 0], [1, 1], 0.1), atol=1e-12)
    np.testing.assert_allclose(dx, 0.1)
