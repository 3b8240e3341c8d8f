"""What the product imports at module level is what its install declares: every third-party
package a module of client_api, planner or server imports on load comes from the base
dependencies or the ``[server]`` extra of pyproject.toml (what ``scripts/demo.sh`` installs),
never from the ``dev`` extra alone. Imports inside functions (optional parts, such as the
``[learn]`` extra) are left out."""

from __future__ import annotations

import ast
import re
import sys
import tomllib
from importlib.metadata import packages_distributions
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PRODUCT = ("client_api", "planner", "server")
OURS = {"client_api", "control", "planner", "server", "tests", "bench"}


def _name(requirement: str) -> str:
    """The normalised distribution name of a requirement such as ``psycopg[binary]==3.3.9``."""
    return re.split(r"[\[=<>!~; ]", requirement, maxsplit=1)[0].lower().replace("_", "-")


def _module_level_imports(path: Path) -> set[str]:
    """Top-level package names imported by the module's own statements (not in functions)."""
    found: set[str] = set()
    tree = ast.parse(path.read_text(), str(path))
    for node in tree.body:
        for child in ast.walk(node) if isinstance(node, ast.If | ast.Try) else [node]:
            if isinstance(child, ast.Import):
                found |= {alias.name.split(".")[0] for alias in child.names}
            elif isinstance(child, ast.ImportFrom) and child.level == 0 and child.module:
                found.add(child.module.split(".")[0])
    return found


def test_every_module_level_import_of_the_product_is_a_declared_dependency() -> None:
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    declared = {_name(r) for r in project["dependencies"] + project[
        "optional-dependencies"]["server"]}
    providers = packages_distributions()
    missing: dict[str, str] = {}
    for part in PRODUCT:
        for path in sorted((ROOT / part).rglob("*.py")):
            for name in _module_level_imports(path) - OURS - set(sys.stdlib_module_names):
                dists = {d.lower().replace("_", "-") for d in providers.get(name, [name])}
                if not dists & declared:
                    missing[f"{path.relative_to(ROOT)}: import {name}"] = ", ".join(sorted(dists))
    assert not missing, ("imported on load but not in the base or [server] dependencies: "
                         f"{missing}")
