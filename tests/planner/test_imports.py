"""The import graph of planner.trajectories: layered, no cycle, the data contract at the bottom."""

from __future__ import annotations

import ast
from pathlib import Path

import planner.trajectories

PACKAGE = Path(planner.trajectories.__file__).parent
PREFIX = "planner.trajectories."


def _imports(path: Path) -> set[str]:
    """Sibling modules ``path`` imports anywhere in its body (a lazy import counts too)."""
    found = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and node.module:
            if node.module == "planner.trajectories":
                found |= {alias.name for alias in node.names}
            elif node.module.startswith(PREFIX):
                found.add(node.module.removeprefix(PREFIX))
        elif isinstance(node, ast.Import):
            found |= {a.name.removeprefix(PREFIX) for a in node.names
                      if a.name.startswith(PREFIX)}
    return found


def _graph() -> dict[str, set[str]]:
    modules = {p.stem for p in PACKAGE.glob("*.py") if p.stem != "__init__"}
    return {m: _imports(PACKAGE / f"{m}.py") & modules for m in modules}


def test_the_module_graph_has_no_cycle():
    graph, done, path = _graph(), set(), []

    def visit(module: str) -> None:
        if module in path:
            cycle = path[path.index(module):] + [module]
            raise AssertionError(f"import cycle: {' -> '.join(cycle)}")
        if module in done:
            return
        path.append(module)
        for dep in sorted(graph[module]):
            visit(dep)
        path.pop()
        done.add(module)

    for module in sorted(graph):
        visit(module)


def test_the_plan_contract_imports_none_of_its_consumers():
    graph = _graph()
    assert graph["timing"] == set()
    assert graph["plan"] <= {"timing"}
    assert graph["goals"] == set()
    assert graph["shortfall"] <= {"plan"}
    for method in ("capt", "staged", "astar", "genetic"):
        assert graph[method] <= {"plan", "timing", "goals", "shortfall"}, method
    assert "script" not in graph["show"] and "show" not in graph["methods"]


def test_the_graph_is_read_from_the_source():
    """The checker sees a lazy import (what hid the old ring) as an import."""
    graph = _graph()
    assert "plan" in graph["script"] and "show" in graph["script"]


def _lazy_planner_imports(path: Path) -> list[str]:
    """``planner.*`` modules imported inside a function or method of ``path``."""
    lazy = []
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
            for inner in ast.walk(node):
                if isinstance(inner, ast.ImportFrom) and (inner.module or "").startswith("planner"):
                    lazy.append(f"{path.name}:{inner.lineno} {inner.module}")
    return lazy


def test_no_planner_import_is_put_off_to_hide_a_cycle():
    """Plans, methods, shows, scripts and the file layer import each other at the top: the
    formation reader sits below the planner and the show-file layer (planner.io) above it."""
    files = [*PACKAGE.glob("*.py"), PACKAGE.parent / "io.py", PACKAGE.parent / "formation_files.py"]
    assert [hit for f in files for hit in _lazy_planner_imports(f)] == []
    assert not any("planner.io" in (_imports_any(f)) for f in PACKAGE.glob("*.py"))


def _imports_any(path: Path) -> set[str]:
    return {node.module for node in ast.walk(ast.parse(path.read_text()))
            if isinstance(node, ast.ImportFrom) and node.module}


def test_formations_load_trimesh_only_for_a_mesh():
    """Every graded script that imports planner.formations would pay trimesh's import
    (0.1-0.3 s a run); only mesh formations need it."""
    import subprocess
    import sys

    code = "import sys, planner.formations; print('trimesh' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True, cwd=Path(__file__).resolve().parents[2]).stdout
    assert out.strip() == "False"
