"""Help text as a person reads it: the sub-commands' docstrings without reStructuredText marks.

The ``showlab`` sub-commands take their ``--help`` description from their module docstring,
written for Sphinx (````code````, ``:func:`name```). :class:`PlainHelpFormatter` shows those as
plain text and keeps the docstring's own line breaks and paragraphs.
"""

from __future__ import annotations

import argparse
import re

#: ``:role:`~target``` -> target (Sphinx cross-references)
_ROLE = re.compile(r":[a-z]+(?::[a-z]+)?:`~?([^`]+)`")
#: ````literal```` or ```literal``` -> literal
_LITERAL = re.compile(r"``?([^`]+)``?")


def plain(text: str) -> str:
    """``text`` with reStructuredText roles and literal quotes removed."""
    return _LITERAL.sub(r"\1", _ROLE.sub(r"\1", text))


class PlainHelpFormatter(argparse.RawDescriptionHelpFormatter):
    """Keeps the description's layout (as RawDescriptionHelpFormatter) and shows the
    description and every option's help as plain text (:func:`plain`)."""

    def _fill_text(self, text: str, width: int, indent: str) -> str:
        return super()._fill_text(plain(text), width, indent)

    def _expand_help(self, action: argparse.Action) -> str:
        return plain(super()._expand_help(action))


class CommandParser(argparse.ArgumentParser):
    """The parser of every ``showlab`` sub-command: help formatted by PlainHelpFormatter."""

    def __init__(self, **kwargs) -> None:
        kwargs.setdefault("formatter_class", PlainHelpFormatter)
        super().__init__(**kwargs)
