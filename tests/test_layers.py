"""The architecture as a test: imports point down the layers of docs/architecture.md, files and
functions stay small (the issue's limits: ~400 lines per file, ~80 lines per function)."""

from __future__ import annotations

import ast
import os

import pytest

ROOT = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "jsph")

#: bottom to top; a module may import from its own package and from lower layers only
LAYERS = [
    {"_version", "kernels", "space", "state", "params", "reference", "checks", "compile_cache", "xla_options"},
    {"layout", "bodies", "memory", "geometry"},
    {"neighbors"},
    {"physics"},
    {"scheme"},
    {"integrator"},
    {"run"},
    {"io"},
    {"driver", "scenes", "calibration"},
    {"cli_calibrate"},
    {"cli", "__init__"},
]
RANK = {p: i for i, layer in enumerate(LAYERS) for p in layer}
MAX_FILE_LINES = 400
MAX_FUNCTION_LINES = 80


def _modules():
    for dp, _, fs in os.walk(ROOT):
        for f in sorted(fs):
            if f.endswith(".py"):
                path = os.path.join(dp, f)
                rel = os.path.relpath(path, os.path.dirname(ROOT))[:-3].replace(os.sep, ".")
                yield path, (rel[: -len(".__init__")] if rel.endswith(".__init__") else rel), f == "__init__.py"


def _package(module: str) -> str:
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else "__init__"


def _imports(path: str, module: str, is_pkg: bool):
    tree = ast.parse(open(path).read())
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = module.split(".") if is_pkg else module.split(".")[:-1]
                base = base[: len(base) - (node.level - 1)]
                target = ".".join(base + ([node.module] if node.module else []))
                names = [target] if node.module else [f"{target}.{a.name}" for a in node.names]
            else:
                names = [node.module or ""]
            for t in names:
                if t.startswith("jsph"):
                    yield node.lineno, t
        elif isinstance(node, ast.Import):
            for a in node.names:
                if a.name.startswith("jsph"):
                    yield node.lineno, a.name


def test_every_package_has_a_layer():
    packages = {_package(m) for _, m, _ in _modules()}
    assert packages <= set(RANK), f"add to LAYERS: {sorted(packages - set(RANK))}"


def test_no_upward_or_sideways_import():
    bad = []
    for path, module, is_pkg in _modules():
        src = _package(module)
        for line, target in _imports(path, module, is_pkg):
            dst = _package(target) if target != "jsph" else "__init__"
            if dst == src:
                continue
            if RANK.get(dst, -1) >= RANK[src]:
                bad.append(f"{os.path.relpath(path, ROOT)}:{line} imports {target} ({dst}, layer {RANK.get(dst)}) "
                           f"from layer {RANK[src]} ({src})")
    assert not bad, "imports against the layering:\n" + "\n".join(bad)


def test_the_layer_test_catches_an_upward_import(tmp_path):
    """Negative control: a module of the kernels layer importing the run layer is flagged."""
    f = tmp_path / "x.py"
    f.write_text("from ..run.core import run_steps\n")
    found = [t for _, t in _imports(str(f), "jsph.kernels.x", False)]
    assert found == ["jsph.run.core"] and RANK[_package(found[0])] > RANK["kernels"]


@pytest.mark.parametrize("limit", [MAX_FILE_LINES])
def test_files_are_small(limit):
    big = [(os.path.relpath(p, ROOT), n) for p, _, _ in _modules() if (n := len(open(p).read().splitlines())) > limit]
    assert not big, f"files over {limit} lines: {big}"


def test_functions_are_small():
    long = []
    for path, _, _ in _modules():
        for node in ast.walk(ast.parse(open(path).read())):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                n = node.end_lineno - node.lineno + 1
                if n > MAX_FUNCTION_LINES:
                    long.append(f"{os.path.relpath(path, ROOT)}:{node.lineno} {node.name} ({n} lines)")
    assert not long, "functions over the limit:\n" + "\n".join(long)
