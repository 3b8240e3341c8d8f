"""The one-way arrows of docs/architecture.md, checked on the source: which top-level parts
each part may import (anywhere in a module, a lazy import included)."""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

#: part -> prefixes of Showlab modules it must never import
FORBIDDEN = {
    "planner": ("client_api", "server"),
    "control": ("client_api", "server"),
    "client_api": ("server.api", "server.db", "server.accounts", "server.runner",
                   "server.grading", "server.cli", "server.viewer"),
    "server/sim": ("server.api", "server.db", "server.accounts", "server.runner",
                   "server.grading", "server.cli", "server.viewer"),
    "server/viewer": ("server.api", "server.db", "server.accounts", "server.runner",
                      "server.grading", "server.cli"),
    "server/runner": ("server.api", "server.db", "server.accounts", "server.cli",
                      "server.viewer"),
    "server/grading": ("server.api", "server.cli", "server.viewer"),
    "server/db": ("server.api", "server.accounts", "server.runner", "server.grading",
                  "server.cli", "server.viewer", "server.sim"),
    "server/accounts": ("server.api", "server.cli", "server.viewer"),
    "server/assignments": ("server.api", "server.cli", "server.viewer", "server.pages"),
    "server/api": ("server.cli",),
    # pages share the API's HTTP layer (deps, state, cookies), never its route modules
    "server/shows": ("server.api", "server.cli", "server.pages"),
    "server/sessions": ("server.cli", "server.pages"),
    "server/pages": ("server.api.routes", "server.cli"),
}


def imported_modules(path: Path) -> set[str]:
    names = set()
    for node in ast.walk(ast.parse(path.read_text(), filename=str(path))):
        if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names.add(node.module)
        elif isinstance(node, ast.Import):
            names |= {alias.name for alias in node.names}
    return names


@pytest.mark.parametrize("part", sorted(FORBIDDEN))
def test_a_part_imports_nothing_above_it(part):
    wrong = [f"{path.relative_to(ROOT)} imports {name}"
             for path in sorted((ROOT / part).rglob("*.py"))
             for name in sorted(imported_modules(path))
             if name.startswith(FORBIDDEN[part])]
    assert not wrong, "\n".join(wrong)


def test_the_course_server_starts_without_scipy_stats_or_the_simulator_compiler() -> None:
    """``showlab serve`` (and every grading worker) imports the app at start: scipy.stats
    (≈ 1 s) and numba stay out of it (P_coll uses scipy.special)."""
    code = ("import sys, server.api.app; "
            "print(sorted(m for m in ('scipy.stats', 'numba') if m in sys.modules))")
    done = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True,
                          text=True, timeout=120, check=True)
    assert done.stdout.strip() == "[]"
