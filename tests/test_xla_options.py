"""jsph's default XLA options (``jsph/xla_options.py``): merged under the caller's, off by the environment,
an option this jaxlib does not know dropped instead of failing the compile, and applied to the driver's
compiled chunk (read off XLA's optimised program, not off a timing)."""

from __future__ import annotations

import equinox as eqx
import jax.numpy as jnp
import pytest

import jsph
from jsph import xla_options
from jsph.driver import chunk as C

YNN = "xla_cpu_experimental_ynn_fusion_type"


def test_defaults_merge_under_the_callers(monkeypatch):
    monkeypatch.delenv(xla_options.ENV, raising=False)
    assert dict(xla_options.default_options()) == {YNN: ""}  # jaxlib 0.10.1 knows the option
    assert xla_options.with_defaults(()) == {YNN: ""}
    # the caller's value wins key by key; other keys are added
    assert xla_options.with_defaults(((YNN, "reduce"), ("xla_backend_optimization_level", 0))) == {
        YNN: "reduce", "xla_backend_optimization_level": 0}


@pytest.mark.parametrize("off", ["0", "off", "No"])
def test_off_by_environment(monkeypatch, off):
    monkeypatch.setenv(xla_options.ENV, off)
    assert xla_options.default_options() == ()
    assert xla_options.with_defaults(()) is None  # jax.jit's own default: no options
    assert xla_options.with_defaults((("xla_backend_optimization_level", 0),)) == {"xla_backend_optimization_level": 0}


def test_unknown_option_is_dropped(monkeypatch):
    assert not xla_options._accepted("xla_jsph_no_such_option", True)
    monkeypatch.setattr(xla_options, "DEFAULTS", (("xla_jsph_no_such_option", True), (YNN, "")))
    assert xla_options.default_options() == ((YNN, ""),)


def test_driver_chunk_is_compiled_with_them():
    sc = jsph.make_scene("taylor_green", dx=1 / 50, time_step="fixed")
    st, _ = C.init_run(sc)
    args = (sc.scheme, sc.search, sc.stepper, (), st, sc.params, 2, jnp.asarray(jnp.inf, st.time.dtype))

    def fusions(fn):
        text = fn.lower(*args).compile().compiled.as_text()
        return sum("ynn_fusion" in line and "=" in line for line in text.splitlines())
    plain = fusions(eqx.filter_jit(C._chunk))
    if plain == 0:
        pytest.skip("this jaxlib forms no YNNPACK fusion in the chunk: nothing to turn off")
    assert fusions(C._jit(C._chunk)) == 0, "the driver's chunk still has YNNPACK fusions"
