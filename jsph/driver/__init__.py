"""The host driver: ``simulate`` (frames, reallocation, blow-up stop, exact resume) and its summary."""

from .simulate import simulate
from .summary import RunSummary

__all__ = ["RunSummary", "simulate"]
