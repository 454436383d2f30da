"""A persistent compilation cache, ON by default: a second run of the same scene does not wait for XLA.

``enable_compile_cache()`` points JAX's persistent compilation cache at ``$XDG_CACHE_HOME/jsph/xla`` (i.e.
``~/.cache/jsph/xla``), or at the directory ``JSPH_COMPILE_CACHE`` names; ``JSPH_COMPILE_CACHE=0`` (``off``,
``false``, ``no``) leaves it off (``1``, ``on``, ``true``, ``yes`` or unset: the default directory). It is called
where runs are compiled: ``run.rollout.jitted`` (rollout, run_batch, calibrate) and ``simulate`` (the driver
and the CLI), never at import; a cache directory the user configured in JAX themselves
(``jax.config.update("jax_compilation_cache_dir", ...)``) is left as it is. The directory is not bounded
(an entry is 0.1-0.5 MB: 125 kB for the default poiseuille's start state, 168 kB for its chunk); JAX's own
bound (``jax_compilation_cache_max_size``) needs the ``filelock`` package and, set on a directory written
without it, fails every write ("Error writing persistent compilation cache entry": its access-time files
are missing), so jsph does not set it. Deleting the directory clears the cache.

Entries are keyed by JAX on the compiled program, the JAX/XLA versions and the backend, so a stale entry is
never used; XLA compiles of >= 1 s are stored (JAX's default threshold). A process killed while JAX writes an
entry can leave it torn: JAX then warns ("Error reading persistent compilation cache entry") and compiles
again; deleting the directory clears it.

Two jaxlib 0.10.1 defects, and what is done about them:

* On some x86 hosts (AMD EPYC here) every entry it loads prints a ~2 kB ``cpu_aot_loader.cc`` error line,
  "Target machine feature +prefer-no-gather is not supported on the host machine" (spurious for an entry
  written on the same machine: XLA compares its LLVM tuning flags with the host's CPU features).
  While JAX looks an entry up (``_quiet_loader``: its cache lookup runs inside ``quiet_cache_loads()``), those
  lines are dropped from the process's stderr (file descriptor 2); every other byte written meanwhile is
  passed through as it is written. ``TF_CPP_MIN_LOG_LEVEL=3`` before JAX loads would hide every C++ log
  line instead.
* Writing an entry crashed a process with a segmentation fault twice in session 5's test suite, in long
  test workers after many earlier compilations (never in a fresh process; a 600-compile stress run with
  the cache on, session 16, did not reproduce it). Runs keep their last good state on disk (frames,
  ``--resume``); ``JSPH_COMPILE_CACHE=0`` turns the cache off, and the test suite runs with it off.
"""

from __future__ import annotations

import contextlib
import os
import sys
import threading

ENV = "JSPH_COMPILE_CACHE"
_OFF = ("0", "off", "false", "no")
_ON = ("", "1", "on", "true", "yes")
#: a stderr line with all of these is the spurious AOT-loader message of jaxlib 0.10.1 (see above)
AOT_NOISE = (b"cpu_aot_loader", b"Target machine feature", b"supported on the host machine")


def default_dir() -> str:
    """``$XDG_CACHE_HOME/jsph/xla`` (``~/.cache/jsph/xla``)."""
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return os.path.join(base, "jsph", "xla")


def cache_dir() -> str | None:
    """The directory ``JSPH_COMPILE_CACHE`` asks for (unset: the default directory; None: off)."""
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
        _quiet_loader()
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
    _quiet_loader()
    return path


def _quiet_loader():
    """Run JAX's cache lookup (where an entry is deserialised and the AOT loader logs) inside
    ``quiet_cache_loads`` (once per process). It is JAX's private ``compilation_cache.get_executable_and_time``,
    looked up by ``jax._src.compiler`` at each call; a JAX without it keeps its lines (nothing else changes)."""
    try:
        from jax._src import compilation_cache as jcc
    except ImportError:
        return
    original = getattr(jcc, "get_executable_and_time", None)
    if original is None or getattr(original, "_jsph_quiet", False):
        return

    def get_executable_and_time(*args, **kwargs):
        with quiet_cache_loads():
            return original(*args, **kwargs)

    get_executable_and_time._jsph_quiet = True
    jcc.get_executable_and_time = get_executable_and_time


_depth = 0
_lock = threading.Lock()


@contextlib.contextmanager
def quiet_cache_loads():
    """While the block runs, drop the AOT loader's spurious lines (``AOT_NOISE``) from file descriptor 2 and
    pass everything else through at once (a pipe read by a thread). A no-op when the cache is off or when an
    enclosing block filters already. A faulthandler enabled by the user writes to the real stderr meanwhile."""
    global _depth
    import jax

    with _lock:
        outer = _depth == 0
        _depth += 1
    try:
        if outer and jax.config.jax_compilation_cache_dir:
            with _filtered_stderr():
                yield
        else:
            yield
    finally:
        with _lock:
            _depth -= 1


@contextlib.contextmanager
def _filtered_stderr():
    """File descriptor 2 through ``_forward`` for the block (as it is where there is no descriptor 2)."""
    import faulthandler

    _flush()
    try:
        saved = os.dup(2)
    except OSError:  # no file descriptor 2 (a closed or embedded stderr): nothing to filter
        yield
        return
    read, write = os.pipe()
    os.dup2(write, 2)
    os.close(write)
    fault_file = os.fdopen(os.dup(saved), "w") if faulthandler.is_enabled() else None
    if fault_file is not None:
        faulthandler.enable(file=fault_file)
    forward = threading.Thread(target=_forward, args=(read, saved), daemon=True)
    forward.start()
    try:
        yield
    finally:
        _flush()
        os.dup2(saved, 2)  # the pipe's last write end closes: the thread reads to the end and stops
        forward.join()
        os.close(read)
        os.close(saved)
        if fault_file is not None:
            faulthandler.enable(file=sys.stderr)
            fault_file.close()


def _flush():
    try:
        sys.stderr.flush()
    except (AttributeError, OSError, ValueError):
        pass


def _forward(read: int, out: int):
    """Copy ``read`` to ``out`` line by line, without the lines that carry every word of ``AOT_NOISE`` (a
    line still open when the block ends is passed on as it is)."""
    pending = b""
    while True:
        chunk = os.read(read, 1 << 16)
        if not chunk:
            break
        *lines, pending = (pending + chunk).split(b"\n")
        _write_all(out, b"".join(line + b"\n" for line in lines if not all(w in line for w in AOT_NOISE)))
    if not all(w in pending for w in AOT_NOISE):
        _write_all(out, pending)


def _write_all(fd: int, data: bytes):
    """Write all of ``data``; a stderr that cannot be written is given up on (the pipe is still drained, so no
    writer ever blocks on it)."""
    try:
        while data:
            data = data[os.write(fd, data):]
    except OSError:
        pass
