"""``showlab`` loads only the command it runs: its help, and a light command like ``submit``,
start without the simulator, the planner, scipy or numba (each command's module is imported
only to run it or show its own help)."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from server.cli import COMMANDS, build_parser

#: Runs ``showlab ARGS`` in-process and prints the top-level packages and showlab modules it
#: imported (beyond the standard library).
PROBE = """
import json, sys
from server.cli import main
try:
    main(sys.argv[1:])
except SystemExit:
    pass
sys.stdout = sys.__stdout__
mods = set(sys.modules)
print(json.dumps(sorted({m.split('.')[0] for m in mods} - set(sys.stdlib_module_names)
                        | {m for m in mods if m.startswith(('server.', 'planner', 'client_api'))})))
"""
HEAVY = {"scipy", "numba", "numpy", "pydantic", "planner", "client_api", "server.sim",
         "server.runner", "viser", "sqlalchemy", "fastapi"}


def loaded(*args: str) -> set[str]:
    done = subprocess.run([sys.executable, "-c", PROBE, *args], capture_output=True, text=True,
                          timeout=120, check=True)
    return set(json.loads(done.stdout.strip().splitlines()[-1]))


@pytest.mark.parametrize("args", [["--help"], ["--version"], ["submit", "--help"]])
def test_help_version_and_submit_start_without_the_heavy_packages(args):
    found = loaded(*args)
    assert not HEAVY & found, sorted(HEAVY & found)
    modules = {m.removeprefix("server.cli.") for m in found if m.startswith("server.cli.")}
    assert modules <= {"help_text", *(a for a in args if a in COMMANDS)}, modules


def test_a_command_loads_its_own_module_only():
    found = loaded("plan", "--help")
    assert "server.cli.plan" in found and "planner" in found  # its choices are the planner's
    assert not {f"server.cli.{name}" for name in COMMANDS if name != "plan"} & found


def test_every_command_is_listed_with_what_it_does_and_takes_its_options(capsys):
    with pytest.raises(SystemExit):
        build_parser([]).parse_args(["--help"])
    listed = capsys.readouterr().out
    for name, summary in COMMANDS.items():
        assert name in listed and summary in " ".join(listed.split()), name
    full = build_parser()
    assert full.parse_args(["submit", "3", "my.py", "--no-wait"]).no_wait
    assert full.parse_args(["plan", "show.json", "--out", "o", "--method", "astar"]).method == \
        "astar"
