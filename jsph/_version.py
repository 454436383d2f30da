"""The package version (bottom layer: io and every other module may import it)."""

__version__ = "0.2.0"
