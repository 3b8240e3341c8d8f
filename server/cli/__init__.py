"""The ``showlab`` command. Each sub-command lives in its own module with a ``register(sub)``
that adds its parser and sets ``func`` (called with the parsed args, returns the exit status).

Bare ``showlab`` prints the help; ``showlab --version`` the installed version."""

from __future__ import annotations

import argparse
import importlib
import os
import sys
from importlib.metadata import PackageNotFoundError, version

from server.cli.help_text import CommandParser

#: Exit status after the reader of stdout closed it (128 + SIGPIPE, as a shell reports it).
EXIT_BROKEN_PIPE = 141

#: Sub-command modules under server.cli, in the order ``showlab --help`` lists them.
COMMANDS = ("run", "score", "view", "plan", "formation", "export", "serve", "admin", "grade",
            "submit", "worker", "learn")


def showlab_version() -> str:
    """The installed distribution's version ("unknown" when run from a bare source tree)."""
    try:
        return version("showlab")
    except PackageNotFoundError:
        return "unknown"


def build_parser() -> argparse.ArgumentParser:
    parser = CommandParser(
        prog="showlab", description="Design, fly, score and view drone light shows.",
        epilog="Run 'showlab COMMAND --help' for a command's options.")
    parser.add_argument("--version", action="version", version=f"showlab {showlab_version()}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in COMMANDS:
        importlib.import_module(f"server.cli.{name}").register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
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
