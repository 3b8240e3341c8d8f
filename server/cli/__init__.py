"""The ``showlab`` command. Each sub-command lives in its own module with a
``register(parser)`` that adds its options to the command's parser and sets ``func`` (called
with the parsed args, returns the exit status); :data:`COMMANDS` lists them.

Bare ``showlab`` prints the help; ``showlab --version`` the installed version."""

from __future__ import annotations

import argparse
import importlib
import os
import sys
from collections.abc import Iterable
from importlib.metadata import PackageNotFoundError, version

from server.cli.help_text import CommandParser

#: Exit status after the reader of stdout closed it (128 + SIGPIPE, as a shell reports it).
EXIT_BROKEN_PIPE = 141

#: Sub-command -> what it does (its line in ``showlab --help``), in the order the help lists
#: them. The command's module ``server.cli.<name>`` adds its options (``register(parser)``,
#: its docstring the description) and is imported only when the command runs or shows its
#: own help: starting one command never loads another's dependencies (the simulator, scipy,
#: the planner, the learning lab).
COMMANDS = {
    "run": "fly a script on the embedded simulator and score it",
    "score": "score a recording: P_coll, makespan, report.json",
    "view": "open a recording, plan or formation in the 3D viewer",
    "plan": "plan a flight through formations (or a show) and its script",
    "formation": "make a formation (shape, text, image, mesh, CSV)",
    "export": "export a recording or plan (Skybrush CSV ZIP, JSON)",
    "serve": "run the course server (pages, API and grading workers)",
    "admin": "manage users, courses and enrolments",
    "grade": "grade scripts against an assignment: reports and a CSV",
    "submit": "submit a script to the course server and wait",
    "worker": "grade runs from the PostgreSQL job queue (any machine)",
    "learn": "train and evaluate the obstacle-field leader",
}


def showlab_version() -> str:
    """The installed distribution's version ("unknown" when run from a bare source tree)."""
    try:
        return version("showlab")
    except PackageNotFoundError:
        return "unknown"


def build_parser(commands: Iterable[str] = COMMANDS) -> argparse.ArgumentParser:
    """``showlab``'s parser: every command listed, and the options of those in ``commands``
    (default: all of them, which imports every command's module)."""
    parser = CommandParser(
        prog="showlab", description="Design, fly, score and view drone light shows.",
        epilog="Run 'showlab COMMAND --help' for a command's options.")
    parser.add_argument("--version", action="version", version=f"showlab {showlab_version()}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    wanted = set(commands)
    for name, summary in COMMANDS.items():
        command = sub.add_parser(name, help=summary)
        if name in wanted:
            module = importlib.import_module(f"server.cli.{name}")
            command.description = module.__doc__
            module.register(command)
    return parser


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    # showlab's own options take no value, so its first other argument names the command
    named = next((arg for arg in argv if not arg.startswith("-")), None)
    parser = build_parser([named] if named in COMMANDS else [])
    args = parser.parse_args(argv)
    if args.command is None:
        parser.print_help()
        return 0
    try:
        return int(args.func(args) or 0)
    except BrokenPipeError:
        # the reader of our output went away (`showlab plan ... | head`): stop quietly, as
        # Unix tools do; stdout is pointed at devnull so the interpreter's final flush is silent
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return EXIT_BROKEN_PIPE


if __name__ == "__main__":
    sys.exit(main())
