"""An assignment's README as safe HTML: CommonMark plus tables (markdown-it-py), fenced code
highlighted by Pygments (CSS classes, styled by ``web/static/showlab.css``).

Safe: raw HTML in the file is shown as text, never passed through (``html=False``), and
markdown-it refuses ``javascript:``/``vbscript:``/``data:`` link targets; so a README cannot
put script on the page.
"""

from __future__ import annotations

from markdown_it import MarkdownIt
from markupsafe import Markup, escape
from pygments import highlight
from pygments.formatters import HtmlFormatter
from pygments.lexers import get_lexer_by_name
from pygments.util import ClassNotFound

_FORMATTER = HtmlFormatter(nowrap=True)


def highlight_code(code: str, language: str) -> str:
    """``code`` as highlighted HTML spans (escaped text when the language is unknown)."""
    try:
        lexer = get_lexer_by_name(language or "text")
    except ClassNotFound:
        return str(escape(code))
    return highlight(code, lexer, _FORMATTER)


def _fence(code: str, language: str, _attrs: str) -> str:
    spans = highlight_code(code, language.split()[0] if language else "")
    return f'<pre class="code"><code>{spans}</code></pre>'


_MD = MarkdownIt("commonmark", {"html": False, "highlight": _fence}).enable("table")


def render_markdown(text: str) -> Markup:
    """Markdown ``text`` as HTML for a template (already safe: see the module docstring)."""
    return Markup(_MD.render(text))  # noqa: S704 - html=False: nothing raw passes through


