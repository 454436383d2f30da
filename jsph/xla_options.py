"""XLA compiler options every jsph run is compiled with (``run.rollout.jitted``, the driver's chunks).

One option today, for the CPU backend: ``xla_cpu_experimental_ynn_fusion_type=""`` turns off XLA's YNNPACK
fusions. With them (jaxlib 0.10.1's default) the pair sums' reductions over the neighbour axis
([N, K, d] -> [N, d]) run as separate YNNPACK kernels beside XLA's own loop fusions; without them XLA fuses
the reduction with the pair term that feeds it. Measured in one process, alternating chunks on a pinned
core (``experiments/bench_xla_options.py``, docs/benchmarks.md): the forward step 4-26 % faster (Taylor-Green
2.5k-40k, dam break 2D and 3D), a rollout's gradient unchanged.
The option is a CPU field of XLA's debug options (no other backend reads it; not run on a GPU here).

``JSPH_XLA_DEFAULTS=0`` (or ``off``/``false``/``no``) compiles with XLA's own defaults; options a caller
passes (``compiler_options=`` of ``rollout``, ``run_batch``, ``calibrate``) override these key by key.
A jaxlib that no longer knows an option drops it (probed once with a one-line program), so an upgrade
never turns into a compile error.
"""

from __future__ import annotations

import functools
import os

ENV = "JSPH_XLA_DEFAULTS"
_OFF = ("0", "off", "false", "no")
DEFAULTS = (("xla_cpu_experimental_ynn_fusion_type", ""),)


@functools.cache
def _accepted(key: str, value) -> bool:
    """Whether this jaxlib compiles with ``{key: value}`` (a tiny program, compiled once per option)."""
    import jax
    import jax.numpy as jnp

    try:
        jax.jit(lambda x: x + 1, compiler_options={key: value}).lower(jnp.zeros(2)).compile()
    except Exception:  # noqa: BLE001 - an unknown or ill-typed option: XLA raises various errors
        return False
    return True


def default_options() -> tuple:
    """jsph's default XLA options as sorted (key, value) pairs (empty when ``JSPH_XLA_DEFAULTS`` is off)."""
    if os.environ.get(ENV, "").strip().lower() in _OFF:
        return ()
    return tuple((k, v) for k, v in DEFAULTS if _accepted(k, v))


def with_defaults(options: tuple = ()) -> dict | None:
    """jsph's defaults updated by the caller's (key, value) pairs, as the dict ``jax.jit`` takes."""
    merged = dict(default_options())
    merged.update(dict(options))
    return merged or None
