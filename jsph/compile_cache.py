"""A persistent compilation cache, on by default: a second run of the same scene does not wait for XLA.

``enable_compile_cache()`` points JAX's persistent compilation cache at ``JSPH_COMPILE_CACHE`` (a
directory) or, by default, ``$XDG_CACHE_HOME/jsph/xla`` (``~/.cache/jsph/xla``). It is called where runs
are compiled: ``run.rollout.jitted`` (rollout, run_batch, calibrate) and ``simulate`` (the driver and
the CLI), never at import. ``JSPH_COMPILE_CACHE=0`` (or ``off``, ``false``, ``no``)
turns it off; a cache directory the user configured in JAX themselves
(``jax.config.update("jax_compilation_cache_dir", ...)``) is left as it is. Entries are keyed by JAX on
the compiled program, the JAX/XLA versions and the backend, so a stale entry is never used; the
cache only saves time (XLA compiles of >= 1 s are stored, JAX's default threshold). A process killed
while JAX writes an entry can leave it torn: JAX then warns ("Error reading persistent compilation
cache entry") and compiles again; deleting the directory clears it.
"""

from __future__ import annotations

import os

ENV = "JSPH_COMPILE_CACHE"
_OFF = ("0", "off", "false", "no")


def cache_dir() -> str | None:
    """The directory the cache uses (None: turned off by ``JSPH_COMPILE_CACHE``)."""
    value = os.environ.get(ENV, "").strip()
    if value.lower() in _OFF:
        return None
    if value:
        return os.path.abspath(os.path.expanduser(value))
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return os.path.join(base, "jsph", "xla")


def enable_compile_cache() -> str | None:
    """Turn the persistent cache on (idempotent); returns the directory in use, or None when off.

    An unusable directory (read-only, not creatable) turns the cache off quietly: it only saves time."""
    import jax

    current = jax.config.jax_compilation_cache_dir
    if current:
        return current  # the user's, or ours from an earlier call
    path = cache_dir()
    if path is None:
        return None
    try:
        os.makedirs(path, exist_ok=True)
    except OSError:
        return None
    if not os.access(path, os.W_OK):
        return None
    jax.config.update("jax_compilation_cache_dir", path)
    return path
