"""Seconds JAX spent tracing, lowering and compiling in this process (``jax.monitoring`` duration events),
so a run reports its time stepping with and without the compilation that happened inside it.

    t0 = compile_seconds(); ...; compiled = compile_seconds() - t0
"""

from __future__ import annotations

import threading

#: the duration events of jax._src.dispatch / pxla: trace to jaxpr, lower to MLIR, XLA backend compile
EVENTS = ("/jax/core/compile/jaxpr_trace_duration", "/jax/core/compile/jaxpr_to_mlir_module_duration",
          "/jax/core/compile/backend_compile_duration")

_lock = threading.Lock()
_total = [0.0]
_registered = [False]


def _listener(event: str, duration: float, **_kwargs) -> None:
    if event in EVENTS:
        with _lock:
            _total[0] += float(duration)


def compile_seconds() -> float:
    """Total compilation seconds so far (the listener is registered on the first call)."""
    if not _registered[0]:
        import jax

        with _lock:
            if not _registered[0]:
                jax.monitoring.register_event_duration_secs_listener(_listener)
                _registered[0] = True
    return _total[0]
