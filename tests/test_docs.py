"""The documentation site builds with ``mkdocs build --strict`` (a broken link, a missing page or an
API reference that no longer resolves fails the tests), and every nav entry exists."""

from __future__ import annotations

import os
import re
import subprocess
import sys

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), ".."))


def _nav_files():
    text = open(os.path.join(ROOT, "mkdocs.yml")).read()
    nav = text.split("\nnav:", 1)[1].split("\n\n", 1)[0]
    return re.findall(r":\s*([\w./-]+\.(?:md|ipynb))\s*$", nav, flags=re.M)


def test_nav_entries_exist():
    files = _nav_files()
    assert "index.md" in files and "getting_started.md" in files and "benchmarks.md" in files
    missing = [f for f in files if not os.path.exists(os.path.join(ROOT, "docs", f))]
    assert not missing, f"nav entries without a page: {missing}"


def test_no_working_notes_in_docs():
    assert not os.path.exists(os.path.join(ROOT, "docs", "_notes"))


def test_mkdocs_build_strict(tmp_path):
    """(needs the docs extra, which the README's test command installs: pip install -e '.[test,docs]')"""
    env = {**os.environ, "NO_MKDOCS_2_WARNING": "1"}
    r = subprocess.run([sys.executable, "-m", "mkdocs", "build", "--strict", "-q", "-d", str(tmp_path / "site")],
                       cwd=ROOT, capture_output=True, text=True, timeout=600, env=env)
    assert r.returncode == 0, (r.stdout + r.stderr)[-4000:]
    site = tmp_path / "site"
    for page in ("index.html", "getting_started/index.html", "benchmarks/index.html", "api/io/index.html",
                 "notebooks/quickstart/index.html"):
        assert (site / page).exists(), page
    api = (site / "api" / "io" / "index.html").read_text()
    assert "FrameWriter" in api and "write_xdmf" in api, "the API reference is generated from the docstrings"
    assert "<img" in (site / "notebooks" / "quickstart" / "index.html").read_text(), "notebook outputs rendered"
