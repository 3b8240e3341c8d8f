"""The ``showlab`` command. Each sub-command lives in its own module with a ``register(sub)``
that adds its parser and sets ``func`` (called with the parsed args, returns the exit status)."""

from __future__ import annotations

import argparse
import importlib
import sys

#: Sub-command modules under server.cli, in the order ``showlab --help`` lists them.
COMMANDS = ("run", "score", "view", "plan", "formation", "export")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="showlab", description="Design, fly, score and view drone light shows.")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for name in COMMANDS:
        importlib.import_module(f"server.cli.{name}").register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    return int(args.func(args) or 0)


if __name__ == "__main__":
    sys.exit(main())
