"""The student library installs light, with the one command the course server shows: ``pip
install <server>/client/showlab_client-<version>-py3-none-any.whl`` into a fresh venv, then an
example flies from it against that server.

The wheel requires the project's base requirements (the server's packages are the
``[server]`` extra), whose closure holds nothing of the server (numba, viser, FastAPI,
SQLAlchemy, ...). Offline: pip installs the wheel from the server's URL with ``--no-deps``,
and the closure's distributions (exactly those the requirements resolve to, computed from
their metadata) are linked from this venv into a folder the fresh venv reads through a
``.pth`` — no ``planner``, no ``server``, so any import of them on the remote path fails.
"""

from __future__ import annotations

import html
import os
import re
import subprocess
import sys
import tomllib
from importlib import metadata
from pathlib import Path

import httpx
import pytest
from packaging.requirements import Requirement

from tests.live.test_flight import ROOT
from tests.server.seed import QUICK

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
    site.mkdir(parents=True, exist_ok=True)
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
    link_distributions(deps, tmp_path / "deps")
    (site / "showlab_deps.pth").write_text(f"{tmp_path / 'deps'}\n")
    command = install_command(server)
    assert command.startswith(f"pip install {server.url}/client/showlab_client-")
    installed = subprocess.run(
        [sys.executable, "-m", "pip", "--python", str(python), *command.split()[1:],
         "--no-deps", "--no-index", "--disable-pip-version-check", "--no-cache-dir"],
        capture_output=True, text=True, timeout=300)
    assert installed.returncode == 0, installed.stdout + installed.stderr
    assert (site / "client_api" / "transports" / "remote.py").is_file()
    requires = subprocess.run([str(python), "-I", "-c", "from importlib import metadata; "
                               "print(metadata.requires('showlab-client'))"],
                              capture_output=True, text=True, check=True).stdout
    assert requires.strip() == repr([str(r) for r in requirements])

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
    for module in ("numba", "fastapi", "sqlalchemy", "viser", "server", "planner"):
        missing = subprocess.run([str(python), "-I", "-c", f"import {module}"],
                                 capture_output=True, text=True)
        assert missing.returncode != 0, f"{module} is importable in the light venv"
    with server.bearer("stu_b") as c:
        kept = [s for s in c.get("/sessions").json()["items"] if s["recording"]]
    assert kept and kept[0]["status"] == "finished"


def install_command(server) -> str:
    """The install command an assignment page of ``server`` shows a student."""
    with server.login("stu_b") as c:
        assignment = server.world.assignments["course-b", QUICK]
        with httpx.Client(base_url=server.url, cookies=c.cookies) as web:
            page = web.get(f"/assignments/{assignment}")
    assert page.status_code == 200, page.text
    found = re.search(r'id="install-cmd">([^<]+)<', page.text)
    assert found, "the assignment page shows no install command"
    return html.unescape(found.group(1))
