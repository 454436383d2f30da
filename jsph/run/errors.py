"""Errors raised at the boundary (host), built from the flags that travel as data."""

from __future__ import annotations

from ..integrator import BAD_NAMES


class SimulationError(RuntimeError):
    """The run stopped: blow-up (non-finite values, particles outside the domain, density out of band)."""


def describe_bad(code: int) -> str:
    names = [name for bit, name in BAD_NAMES.items() if int(code) & bit]
    return ", ".join(names) if names else "none"
