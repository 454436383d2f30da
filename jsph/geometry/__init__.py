"""Particle generation on the host (pure NumPy): uniform lattices, graded fills, seed models.

- :func:`lattice` / :func:`uniform_fill`: cell-centred uniform lattice in a box.
- :func:`seed_nnps_model`: the graded 300 x 300 NNPS models of Shi et al. (2017).
"""

from ._lattice import lattice, uniform_fill
from ._result import GradedSet
from ._seed_models import SEED_MODELS, seed_nnps_model

__all__ = ["GradedSet", "SEED_MODELS", "lattice", "seed_nnps_model", "uniform_fill"]
