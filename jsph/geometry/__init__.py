"""Particle generation on the host (pure NumPy): uniform lattices, graded fills, seed models, initial density.

- :func:`lattice` / :func:`uniform_fill`: cell-centred uniform lattice in a box.
- :func:`graded_fill`: particles graded from dx_min at a region of interest (:class:`Point`,
  :class:`Plane`, :class:`BoxSurface`, :class:`Sphere`) to ratio*dx_min, tiling the box exactly
  (Shi et al. 2017's "particle diffusion distribution model").
- :func:`graded_spacing` / :func:`graded_edges`: the fill's spacing law as a field of the ROI
  distance, and cells along a segment that follow a spacing field (graded wall layers).
- :func:`graded_reach`: the stretching ratio a graded fill reached vs the requested one, why it falls
  short (region too small for the growth) and what to change (:class:`GradedReachWarning`).
- :func:`seed_nnps_model`: the graded 300 x 300 NNPS models of Shi et al. (2017).
- :func:`polygon_layers` / :func:`polygon_contains` / :func:`polygon_properties`: 2D rigid-body shapes
  (dummy-particle rows along the edges, inside test, area, centroid, polar moment).
- :func:`hydrostatic_density`: Tait-inverse hydrostatic density (no initial pressure shock).
- :func:`summation_density` / :func:`summation_density_error`: host reference sum_j m_j W_ij and
  the initial density error of a particle set.

Everything returns NumPy float64 arrays; ``Particles.create(position, spacing=spacing,
density=rho)`` turns them into state (m = rho spacing^d, h = 1.23 spacing).
"""

from ._density import DensityError, hydrostatic_density, summation_density, summation_density_error
from ._graded_fill import graded_fill
from ._lattice import lattice, uniform_fill
from ._polygon import polygon_contains, polygon_distance, polygon_layers, polygon_properties
from ._reach import GradedReach, GradedReachWarning, distance_to_reach, graded_reach, growth_to_reach
from ._result import GradedSet
from ._roi import AbstractROI, BoxSurface, Plane, Point, Sphere
from ._seed_models import SEED_MODELS, seed_nnps_model
from ._spacing import graded_edges, graded_spacing

__all__ = [
    "SEED_MODELS",
    "AbstractROI",
    "BoxSurface",
    "DensityError",
    "GradedReach",
    "GradedReachWarning",
    "GradedSet",
    "Plane",
    "Point",
    "Sphere",
    "distance_to_reach",
    "graded_edges",
    "graded_fill",
    "graded_reach",
    "graded_spacing",
    "growth_to_reach",
    "hydrostatic_density",
    "lattice",
    "polygon_contains",
    "polygon_distance",
    "polygon_layers",
    "polygon_properties",
    "seed_nnps_model",
    "summation_density",
    "summation_density_error",
    "uniform_fill",
]
