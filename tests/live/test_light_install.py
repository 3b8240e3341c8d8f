"""The student library installs light: the project's base requirements (what ``pip install
showlab`` resolves; the server's packages are the ``[server]`` extra) pull nothing of the
server (numba, viser, FastAPI, SQLAlchemy, ...), and an example flies from a fresh venv that
holds only ``client_api`` and that dependency closure, against a running course server.

Offline: the closure's distributions are linked from this venv's site-packages (exactly those
the requirements resolve to, computed from their metadata), and ``client_api`` is copied in
alone — no ``planner``, no ``server``, so any import of them on the remote path fails here.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import tomllib
from importlib import metadata
from pathlib import Path

import pytest
from packaging.requirements import Requirement

from tests.live.test_flight import ROOT

pytestmark = pytest.mark.slow

#: What a laptop flying on the course server must never need.
SERVER_ONLY = ("numba", "llvmlite", "scipy", "viser", "fastapi", "uvicorn", "sqlalchemy",
               "alembic", "psycopg", "trimesh", "pillow", "argon2-cffi")
SERVER_MODULES = ("numba", "scipy", "viser", "fastapi", "uvicorn", "sqlalchemy", "trimesh",
                  "PIL", "server", "planner")


def base_requirements() -> list[Requirement]:
    """``project.dependencies`` of pyproject.toml: what ``pip install showlab`` installs."""
    with open(ROOT / "pyproject.toml", "rb") as f:
        project = tomllib.load(f)["project"]
    assert "server" in project["optional-dependencies"]
    return [Requirement(line) for line in project["dependencies"]]


def closure(requirements: list[Requirement]) -> set[str]:
    """Every distribution (normalised name) the requirements pull in, transitively."""
    seen: set[str] = set()
    todo = list(requirements)
    while todo:
        req = todo.pop()
        name = req.name.lower().replace("_", "-")
        if name in seen:
            continue
        seen.add(name)
        for line in metadata.distribution(name).requires or []:
            sub = Requirement(line)
            if sub.marker is None or sub.marker.evaluate({"extra": ""}):
                todo.append(sub)
    return seen


def link_distributions(names: set[str], site: Path) -> None:
    """Make ``site`` hold exactly these installed distributions (symlinks to their files)."""
    for name in names:
        dist = metadata.distribution(name)
        base = Path(dist.locate_file(""))
        tops = {Path(str(f)).parts[0] for f in dist.files or []}
        for top in tops:
            if top.endswith(".."):  # files outside site-packages (scripts)
                continue
            target = base / top
            if target.exists() and not (site / top).exists():
                (site / top).symlink_to(target)


def test_the_student_library_alone_flies_an_example_on_a_course_server(server, tmp_path):
    requirements = base_requirements()
    assert {r.name.lower() for r in requirements} == {"numpy", "pydantic", "websockets"}
    deps = closure(requirements)
    assert not deps & set(SERVER_ONLY), deps

    venv = tmp_path / "venv"
    subprocess.run([sys._base_executable, "-m", "venv", "--without-pip", str(venv)],
                   check=True, timeout=120)
    python = venv / "bin" / "python"
    site = Path(subprocess.run([str(python), "-c", "import sysconfig; "
                                "print(sysconfig.get_paths()['purelib'])"],
                               check=True, capture_output=True, text=True).stdout.strip())
    link_distributions(deps, site)
    shutil.copytree(ROOT / "client_api", site / "client_api",
                    ignore=shutil.ignore_patterns("__pycache__"))

    token, _ = server.token("stu_b")
    runner = tmp_path / "fly.py"
    runner.write_text(
        "import runpy, sys\n"
        f"runpy.run_path({str(ROOT / 'examples' / 'lit_square.py')!r}, run_name='__main__')\n"
        "import client_api\n"
        "print('CLIENT', client_api.__file__)\n"
        f"print('LOADED', sorted(m for m in {SERVER_MODULES!r} if m in sys.modules))\n")
    env = {k: v for k, v in os.environ.items() if not k.startswith(("SHOWLAB_", "PYTHON"))}
    env.update(SHOWLAB_SERVER=server.url, SHOWLAB_TOKEN=token, SHOWLAB_SPEED="0",
               SHOWLAB_KEEP="1")
    flown = subprocess.run([str(python), "-I", str(runner)], env=env, cwd=tmp_path,
                           capture_output=True, text=True, timeout=300)
    assert flown.returncode == 0, flown.stderr
    assert f"CLIENT {site}" in flown.stdout  # the installed library, not this tree
    assert "LOADED []" in flown.stdout
    assert "at corner (0, 0)" in flown.stdout
    for module in ("numba", "fastapi", "sqlalchemy", "viser"):
        missing = subprocess.run([str(python), "-I", "-c", f"import {module}"],
                                 capture_output=True, text=True)
        assert missing.returncode != 0, f"{module} is importable in the light venv"
    with server.bearer("stu_b") as c:
        kept = [s for s in c.get("/sessions").json()["items"] if s["recording"]]
    assert kept and kept[0]["status"] == "finished"
