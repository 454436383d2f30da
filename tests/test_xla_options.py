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

    def fusions(lowered):
        text = lowered.compile().compiled.as_text()
        return sum("ynn_fusion" in line and "=" in line for line in text.splitlines())
    plain = fusions(eqx.filter_jit(C._chunk).lower(*args))
    if plain == 0:
        pytest.skip("this jaxlib forms no YNNPACK fusion in the chunk: nothing to turn off")
    assert fusions(C.lower_chunk(*args)) == 0, "the driver's chunk still has YNNPACK fusions"


def test_rollout_nested_in_a_callers_jit_with_concrete_inputs():
    # params closed over (concrete) inside the caller's jit: the rollout's own jit is nested there, where
    # JAX forbids compiler options, so jsph must pass none (a ValueError from JAX otherwise)
    import jax

    from jsph.run.rollout import make_rollout

    sc = jsph.make_scene("taylor_green", dx=1 / 12)
    fn = make_rollout(sc, 3, compiler_options={"xla_backend_optimization_level": 0})
    inside = jax.jit(lambda: fn(sc.params).info.kinetic_energy[-1])()
    top = fn(sc.params).info.kinetic_energy[-1]
    assert float(inside) == pytest.approx(float(top), rel=1e-5)  # float32 round-off of other fusions


def test_bad_environment_value_is_one_line_error(monkeypatch):
    monkeypatch.setenv(xla_options.ENV, "of")
    with pytest.raises(ValueError, match=r"JSPH_XLA_DEFAULTS: expected one of 0/off/false/no .* got 'of'"):
        xla_options.default_options()
