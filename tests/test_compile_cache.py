"""The persistent compilation cache (``jsph/compile_cache.py``): off by default (jaxlib 0.10.1 can crash
while writing an entry), on by the environment variable, the user's own JAX setting respected; a second process compiling the same
rollout takes it from the cache (counted by JAX's own cache-hit events, not by a wall time)."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

CHILD = r"""
import jax, jax.monitoring
hits = []
jax.monitoring.register_event_listener(lambda name, **kw: hits.append(name) if name == "/jax/compilation_cache/cache_hits" else None)
import jsph
from jsph.compile_cache import enable_compile_cache
scene = jsph.make_scene("taylor_green", dx=1 / 12)
jax.block_until_ready(jsph.rollout(scene, scene.params, 3).final.position)
print("DIR", jax.config.jax_compilation_cache_dir or None, "HITS", len(hits))
"""


def _child(env):
    r = subprocess.run([sys.executable, "-c", CHILD], capture_output=True, text=True, timeout=300,
                       env={**os.environ, **env, "JAX_PLATFORMS": "cpu"})
    assert r.returncode == 0, r.stderr[-2000:]
    words = r.stdout.split()
    return words[words.index("DIR") + 1], int(words[words.index("HITS") + 1])


def test_second_process_hits_the_cache(tmp_path):
    cache = tmp_path / "xla"
    # threshold 0: every compile is stored, so the tiny test program is cached like a real run's
    env = {"JSPH_COMPILE_CACHE": str(cache), "JAX_PERSISTENT_CACHE_MIN_COMPILE_TIME_SECS": "0"}
    d1, hits1 = _child(env)
    assert d1 == str(cache)
    assert any(cache.iterdir()), "nothing was written to the cache"
    d2, hits2 = _child(env)
    # the first process may already hit its own entries (the same program compiled twice); the second
    # finds every program of the first one
    assert hits2 > hits1, (hits1, hits2)


@pytest.mark.parametrize("off", ["off"])  # "0" and the other spellings share one code path (compile_cache._OFF)
def test_off_by_environment(tmp_path, off):
    d, hits = _child({"JSPH_COMPILE_CACHE": off, "XDG_CACHE_HOME": str(tmp_path)})
    assert d == "None" and hits == 0
    assert not (tmp_path / "jsph").exists()


def test_off_by_default(tmp_path):
    env = {k: v for k, v in os.environ.items() if k != "JSPH_COMPILE_CACHE"}
    r = subprocess.run([sys.executable, "-c", CHILD], capture_output=True, text=True, timeout=300,
                       env={**env, "XDG_CACHE_HOME": str(tmp_path), "JAX_PLATFORMS": "cpu"})
    assert r.returncode == 0, r.stderr[-2000:]
    assert "DIR None" in r.stdout and not (tmp_path / "jsph").exists()


def test_default_dir_and_user_setting(tmp_path, monkeypatch):
    from jsph import compile_cache

    monkeypatch.setenv("JSPH_COMPILE_CACHE", "on")
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    assert compile_cache.cache_dir() == os.path.join(str(tmp_path), "jsph", "xla")
    monkeypatch.delenv("JSPH_COMPILE_CACHE")
    assert compile_cache.cache_dir() is None
    import jax

    before = jax.config.jax_compilation_cache_dir
    try:
        jax.config.update("jax_compilation_cache_dir", str(tmp_path / "mine"))
        assert compile_cache.enable_compile_cache() == str(tmp_path / "mine")  # the user's choice stays
    finally:
        jax.config.update("jax_compilation_cache_dir", before)
