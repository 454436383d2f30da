"""Smoothing kernels: choose by instance, e.g. ``CubicSpline()``."""

from ._base import AbstractKernel
from ._cubic_spline import CubicSpline
from ._quintic_spline import QuinticSpline
from ._wendland_c2 import WendlandC2

KERNELS = {"cubic": CubicSpline, "wendland": WendlandC2, "quintic": QuinticSpline}

__all__ = ["AbstractKernel", "CubicSpline", "QuinticSpline", "WendlandC2", "KERNELS"]
