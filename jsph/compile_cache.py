"""A persistent compilation cache, OPT-IN: a second run of the same scene does not wait for XLA.

``enable_compile_cache()`` points JAX's persistent compilation cache at ``JSPH_COMPILE_CACHE`` when that
names a directory (``1``, ``on``, ``true`` or ``yes``: the default ``$XDG_CACHE_HOME/jsph/xla``, i.e.
``~/.cache/jsph/xla``). Unset (or ``0``, ``off``, ...) leaves the cache off. It is called where runs are
compiled: ``run.rollout.jitted`` (rollout, run_batch, calibrate) and ``simulate`` (the driver and the CLI),
never at import; a cache directory the user configured in JAX themselves
(``jax.config.update("jax_compilation_cache_dir", ...)``) is left as it is.

Why opt-in: with jax/jaxlib 0.10.1 on CPU, writing an entry (``LoadedExecutable.serialize()`` inside JAX's
``put_executable_and_time``) crashed a process with a segmentation fault, intermittently, after many
earlier compilations in the same process (seen twice in the test suite, in different tests, never in a
fresh process; a 600-compile stress run with the cache on did not reproduce it, session 16). A crash of a
long run is worse than its compile time, so the cache is off unless asked for. Also, on some x86 hosts (AMD
EPYC here) jaxlib 0.10.1 prints two long ``cpu_aot_loader.cc`` "Target machine feature +prefer-no-gather is not
supported on the host machine" errors for every entry it loads, spurious for an entry written on the same
machine; ``TF_CPP_MIN_LOG_LEVEL=3`` in the environment before JAX loads silences them (and every other C++
log line). Entries are keyed by JAX on the compiled program, the JAX/XLA versions and the backend, so a stale
entry is never used; XLA compiles of >= 1 s are stored (JAX's default threshold). A process killed while
JAX writes an entry can leave it torn: JAX then warns ("Error reading persistent compilation cache
entry") and compiles again; deleting the directory clears it.
"""

from __future__ import annotations

import os

ENV = "JSPH_COMPILE_CACHE"
_OFF = ("", "0", "off", "false", "no")
_ON = ("1", "on", "true", "yes")


def default_dir() -> str:
    """``$XDG_CACHE_HOME/jsph/xla`` (``~/.cache/jsph/xla``)."""
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return os.path.join(base, "jsph", "xla")


def cache_dir() -> str | None:
    """The directory ``JSPH_COMPILE_CACHE`` asks for (None: the cache stays off, the default)."""
    value = os.environ.get(ENV, "").strip()
    if value.lower() in _OFF:
        return None
    if value.lower() in _ON:
        return default_dir()
    return os.path.abspath(os.path.expanduser(value))


def enable_compile_cache() -> str | None:
    """Turn the persistent cache on if ``JSPH_COMPILE_CACHE`` asks for it (idempotent); returns the directory
    in use, or None when off.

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
