"""The layout rules a newcomer relies on, checked on the source itself.

- the arrows between packages point one way (the CLI on top; controllers never import mujoco
  or the runner; design imports neither mujoco nor outputs; the plant imports no controller and
  no design module);
- no function over 80 lines, no module over 400 (the CLI's argument table included);
- nothing in the repository points to a file outside it.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("hdfrms_mj", "controllers")
SOURCES = sorted(p for pkg in PACKAGES for p in (ROOT / pkg).rglob("*.py"))
MAX_FUNCTION_LINES = 80
MAX_MODULE_LINES = 400


def _module(path: Path) -> str:
    return ".".join(path.relative_to(ROOT).with_suffix("").parts)


def _imports(path: Path) -> set[str]:
    """Every module a file imports, at any depth (function-level imports included)."""
    tree = ast.parse(path.read_text())
    found = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            found.add(node.module)
    return found


def _in(package: str, name: str) -> bool:
    return name == package or name.startswith(package + ".")


FORBIDDEN = {
    # importer package: packages it must not import
    "controllers": ("mujoco", "dm_control", "hdfrms_mj.runs", "hdfrms_mj.plant.plant",
                    "hdfrms_mj.plant.plugin", "hdfrms_mj.outputs", "hdfrms_mj.cli"),
    "hdfrms_mj.design": ("mujoco", "dm_control", "hdfrms_mj.outputs", "hdfrms_mj.runs",
                         "controllers", "hdfrms_mj.cli"),
    "hdfrms_mj.plant": ("controllers", "hdfrms_mj.design", "hdfrms_mj.runs",
                        "hdfrms_mj.outputs", "hdfrms_mj.cli"),
    "hdfrms_mj.outputs": ("controllers", "hdfrms_mj.cli"),
}


@pytest.mark.parametrize("path", SOURCES, ids=_module)
def test_imports_point_one_way(path):
    module = _module(path)
    imported = _imports(path)
    if module != "hdfrms_mj.cli":
        assert not any(_in("hdfrms_mj.cli", name) for name in imported), \
            f"{module} imports the CLI: nothing but the console script may"
    for package, banned in FORBIDDEN.items():
        if not _in(package, module):
            continue
        bad = sorted(name for name in imported for b in banned if _in(b, name))
        assert not bad, f"{module} imports {bad}"


def _function_lengths(path: Path):
    tree = ast.parse(path.read_text())
    for node in ast.walk(tree):
        if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
            yield node.name, node.lineno, node.end_lineno - node.lineno + 1


@pytest.mark.parametrize("path", SOURCES, ids=_module)
def test_functions_and_modules_stay_short(path):
    long_functions = [f"{name} (line {line}: {n} lines)"
                      for name, line, n in _function_lengths(path)
                      if n > MAX_FUNCTION_LINES]
    assert not long_functions, f"{_module(path)}: functions over {MAX_FUNCTION_LINES} lines: " \
                               f"{long_functions}"
    lines = len(path.read_text().splitlines())
    assert lines <= MAX_MODULE_LINES, f"{_module(path)} has {lines} lines, over {MAX_MODULE_LINES}"


def _tracked_text_files():
    for path in ROOT.rglob("*"):
        rel = path.relative_to(ROOT)
        if rel.parts[0] in (".git", ".venv", "build", "videos") or "__pycache__" in rel.parts:
            continue
        if path.is_file() and path.suffix in (".py", ".md", ".toml", ".txt", ".xml", ".cfg"):
            yield rel, path


def test_nothing_points_outside_the_repository():
    # the developers' spec files and their folder, spelled in pieces so that this file does
    # not name them itself
    outside = tuple(a + b for a, b in (("PHYSICS", ".md"), ("PRODUCT", ".md"), ("STYLE", ".md"),
                                       ("../", "shared"), ("shared/", "spec"),
                                       ("shared/", "seeds")))
    hits = [f"{rel}: {word}" for rel, path in _tracked_text_files()
            for word in outside if word in path.read_text(errors="replace")]
    assert not hits, f"references to files outside the repository: {hits}"
