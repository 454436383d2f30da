"""The persistent compilation cache (``jsph/compile_cache.py``): on by default in the user's cache directory,
off by the environment variable, the user's own JAX setting respected, bounded in size; a second process
compiling the same rollout takes it from the cache (counted by JAX's own cache-hit events, not by a wall
time), and the AOT loader's spurious lines of jaxlib 0.10.1 are dropped from stderr, nothing else."""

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


def test_on_by_default_in_the_users_cache_directory(tmp_path):
    """Unset: ``$XDG_CACHE_HOME/jsph/xla``, filled by the first process, hit by the second, whose stderr has
    none of the AOT loader's lines (on hosts that print them: the filter; elsewhere there are none)."""
    env = {k: v for k, v in os.environ.items() if k != "JSPH_COMPILE_CACHE"}
    env.update({"XDG_CACHE_HOME": str(tmp_path), "JAX_PLATFORMS": "cpu",
                "JAX_PERSISTENT_CACHE_MIN_COMPILE_TIME_SECS": "0"})
    runs = [subprocess.run([sys.executable, "-c", CHILD], capture_output=True, text=True, timeout=300, env=env)
            for _ in range(2)]
    for r in runs:
        assert r.returncode == 0, r.stderr[-2000:]
        assert f"DIR {tmp_path / 'jsph' / 'xla'}" in r.stdout
    assert int(runs[1].stdout.split()[-1]) > 0  # hits in the second process
    assert "cpu_aot_loader" not in runs[1].stderr


def test_quiet_cache_loads_drops_only_the_aot_loader_lines(capfd, monkeypatch):
    """Written to file descriptor 2 inside the block: the AOT loader's line goes, every other byte stays (in
    order, an unterminated last line included); outside the block, or with the cache off, nothing is dropped."""
    import jax

    from jsph import compile_cache

    noise = (b"E1224 21:34:22.928307 10423 cpu_aot_loader.cc:195] Loading XLA:CPU AOT result. Target machine "
             b"feature +prefer-no-gather is not  supported on the host machine. Machine type ...\n")
    before = jax.config.jax_compilation_cache_dir
    try:
        jax.config.update("jax_compilation_cache_dir", "/nonexistent-but-set")
        with compile_cache.quiet_cache_loads():
            os.write(2, b"first line\n" + noise + b"a cpu_aot_loader.cc line about something else\n")
            with compile_cache.quiet_cache_loads():  # nested: the outer block filters
                os.write(2, noise + b"inner\n")
            os.write(2, b"no newline at the end")
        os.write(2, b"\nafter: " + noise)
    finally:
        jax.config.update("jax_compilation_cache_dir", before)
    err = capfd.readouterr().err
    assert err == ("first line\na cpu_aot_loader.cc line about something else\ninner\n"
                   "no newline at the end\nafter: " + noise.decode())
    monkeypatch.setattr(compile_cache, "_depth", 0)
    with compile_cache.quiet_cache_loads():  # cache off (the test suite's setting): a no-op
        os.write(2, noise)
    assert capfd.readouterr().err == noise.decode()


def test_default_dir_and_user_setting(tmp_path, monkeypatch):
    from jsph import compile_cache

    monkeypatch.setenv("JSPH_COMPILE_CACHE", "on")
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    assert compile_cache.cache_dir() == os.path.join(str(tmp_path), "jsph", "xla")
    monkeypatch.delenv("JSPH_COMPILE_CACHE")
    assert compile_cache.cache_dir() == os.path.join(str(tmp_path), "jsph", "xla")  # unset: on
    monkeypatch.setenv("JSPH_COMPILE_CACHE", "0")
    assert compile_cache.cache_dir() is None
    import jax

    before = jax.config.jax_compilation_cache_dir
    try:
        jax.config.update("jax_compilation_cache_dir", str(tmp_path / "mine"))
        assert compile_cache.enable_compile_cache() == str(tmp_path / "mine")  # the user's choice stays
    finally:
        jax.config.update("jax_compilation_cache_dir", before)
