"""Modes chosen once per scene, validated at construction (enums, not free strings).

HMode      how each particle's smoothing length is set (``physics/smoothing_length.py``).
HAverage   how a pair averages h_i and h_j (``physics/pairs.py``).
WallBC     the velocity walls show to viscous terms (Adami et al. 2012).
"""

from __future__ import annotations

import enum


class _Mode(str, enum.Enum):
    @classmethod
    def parse(cls, value, name: str):
        """The member for ``value`` (a member or its string), or a one-line ValueError naming ``name``."""
        if isinstance(value, cls):
            return value
        try:
            return cls(value)
        except ValueError:
            valid = " | ".join(m.value for m in cls)
            raise ValueError(f"{name}: must be one of {valid}, got {value!r}") from None

    def __str__(self) -> str:
        return self.value


class HMode(_Mode):
    CONSTANT = "constant"
    FIXED = "fixed"
    ADAPTIVE = "adaptive"


class HAverage(_Mode):
    MEAN = "mean"
    KERNEL = "kernel"


class WallBC(_Mode):
    NO_SLIP = "no_slip"
    FREE_SLIP = "free_slip"
