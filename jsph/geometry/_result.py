"""The host-side result of every generator: positions and the particles' own spacing."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np


class GradedSet(NamedTuple):
    """Particles filling a region; unpacks as ``position, spacing = gen(...)``.

    position [N, d] float64; spacing [N] float64, the particle's own dx = (cell area)^(1/2) or
    (cell volume)^(1/3) (Shi et al. 2017), so ``spacing**d`` sums to the filled volume.
    Callers set h = 1.23 * spacing (cubic spline) and m = rho0 * spacing**d
    (``jsph.state.Particles.create`` does both by default).
    """

    position: np.ndarray
    spacing: np.ndarray

    @property
    def n(self) -> int:
        return int(self.position.shape[0])

    @property
    def dim(self) -> int:
        return int(self.position.shape[1])

    @property
    def volume(self) -> np.ndarray:
        """Per-particle volume spacing^d, [N]."""
        return self.spacing**self.dim
