"""The guest's compiled copy of client_api and planner: a sandboxed script imports them from
bytecode made by the host (whatever the source tree holds), cannot write to them, and every
project module a guest can import is in the copy."""

from __future__ import annotations

import textwrap
from pathlib import Path

import pytest

import client_api
from server.runner.guestlib import PACKAGES, guest_library
from server.runner.outcome import Outcome
from server.runner.run import run_sandboxed
from server.runner.sandbox import Limits
from server.sim.config import EngineConfig
from tests.runner.conftest import needs_bwrap

PROBE = textwrap.dedent("""
    import os
    import client_api.show, planner.formations
    for module in (client_api.show, planner.formations):
        print(module.__name__, os.path.exists(module.__cached__))
    try:
        open(client_api.show.__file__, "a")
    except OSError as exc:
        print("write", type(exc).__name__)
""")


def test_the_copy_holds_every_module_compiled_and_read_only() -> None:
    folder = guest_library()
    assert folder != Path(client_api.__path__[0]).parent
    for name, package in PACKAGES.items():
        sources = sorted(p.relative_to(package.__path__[0])
                         for p in Path(package.__path__[0]).rglob("*.py"))
        assert sorted(p.relative_to(folder / name) for p in (folder / name).rglob("*.py")) \
            == sources
        for rel in sources:
            copy = folder / name / rel
            assert copy.read_bytes() == (Path(package.__path__[0]) / rel).read_bytes()
            cached = list((copy.parent / "__pycache__").glob(f"{copy.stem}.cpython-*.pyc"))
            assert cached, f"{copy} has no bytecode"
            assert copy.stat().st_mode & 0o222 == 0
    assert guest_library() == folder  # once per process


@needs_bwrap
@pytest.mark.parametrize("mode", ["bubblewrap", "rlimits"])
def test_a_guest_imports_bytecode_and_cannot_change_it(mode) -> None:
    result = run_sandboxed(PROBE, EngineConfig(n_drones=1), Limits(wall_s=20.0), mode=mode)
    assert result.outcome is Outcome.OK, (result.message, result.stderr)
    assert result.stdout.split("\n")[:3] == ["client_api.show True", "planner.formations True",
                                             "write PermissionError"]
