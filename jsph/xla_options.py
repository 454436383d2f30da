"""XLA compiler options every jsph run is compiled with (``run.rollout.jitted``, the driver's chunks).

One option today, for the CPU backend: ``xla_cpu_experimental_ynn_fusion_type=""`` turns off XLA's YNNPACK
fusions. With them (jaxlib 0.10.1's default) the pair sums' reductions over the neighbour axis
([N, K, d] -> [N, d]) run as separate YNNPACK kernels beside XLA's own loop fusions; without them XLA fuses
the reduction with the pair term that feeds it. Measured in one process, alternating chunks on a pinned
core (``experiments/bench_xla_options.py``, docs/benchmarks.md): the forward step 4-26 % faster (Taylor-Green
2.5k-40k, dam break 2D and 3D), a rollout's gradient unchanged.
The option is a CPU field of XLA's debug options (no other backend reads it; not run on a GPU here).

``JSPH_XLA_DEFAULTS=0`` (or ``off``/``false``/``no``) compiles with XLA's own defaults (unset, ``1``, ``on``,
``true``, ``yes``: jsph's); any other value is a one-line error. It is read when a program is first compiled
(each compiled program keeps the options it was compiled with): set it before the first run of a process.
Options a caller passes (``compiler_options=`` of ``rollout``, ``run_batch``, ``calibrate``) override these
key by key. Only the step loops use them (the driver's chunks, rollouts, batches, calibration); the small
host-side jits (probes, restart, geometry) compile with XLA's defaults.
A jaxlib that no longer knows an option drops it (probed once with a one-line program), so an upgrade
never turns into a compile error.
"""

from __future__ import annotations

import functools
import os

ENV = "JSPH_XLA_DEFAULTS"
_OFF = ("0", "off", "false", "no")
_ON = ("", "1", "on", "true", "yes")
DEFAULTS = (("xla_cpu_experimental_ynn_fusion_type", ""),)


@functools.cache
def _accepted(key: str, value) -> bool:
    """Whether this jaxlib compiles with ``{key: value}`` (a tiny program, compiled once per option)."""
    import jax
    import numpy as np

    try:  # a NumPy argument: concrete even when the first call comes from inside a caller's trace
        jax.jit(lambda x: x + 1, compiler_options={key: value}).lower(np.zeros(2, np.float32)).compile()
    except Exception as e:  # noqa: BLE001 - XLA raises JaxRuntimeError / ValueError / TypeError variants
        text = str(e)
        if "option" in text.lower() or "INVALID_ARGUMENT" in text:
            return False
        raise
    return True


def default_options() -> tuple:
    """jsph's default XLA options as sorted (key, value) pairs (empty when ``JSPH_XLA_DEFAULTS`` is off)."""
    value = os.environ.get(ENV, "").strip().lower()
    if value in _OFF:
        return ()
    if value not in _ON:
        raise ValueError(f"{ENV}: expected one of 0/off/false/no (XLA's defaults) or 1/on/true/yes (jsph's), "
                         f"got {os.environ[ENV]!r}")
    return tuple((k, v) for k, v in DEFAULTS if _accepted(k, v))


def with_defaults(options: tuple = ()) -> dict | None:
    """jsph's defaults updated by the caller's (key, value) pairs, as the dict ``jax.jit`` takes."""
    merged = dict(default_options())
    merged.update(dict(options))
    return merged or None
