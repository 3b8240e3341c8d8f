"""The pages' helpers on their own: safe Markdown, SVG charts, flash signatures, output
clipping, form errors."""

from __future__ import annotations

import numpy as np
from fastapi import FastAPI, Request
from fastapi.responses import PlainTextResponse, Response
from fastapi.testclient import TestClient

from server.pages.flash import COOKIE, flash, pop_flashes
from server.pages.forms import FormErrors
from server.pages.markdown import render_markdown
from server.pages.plots import Mark, Series, bar_chart, line_chart
from server.pages.run_view import OUTPUT_HEAD, OUTPUT_TAIL, clipped_output


def test_markdown_passes_no_raw_html_or_script_links_and_highlights_code() -> None:
    html = render_markdown("# Title\n\n<script>alert(1)</script>\n\n<img src=x onerror=y>\n\n"
                           "[click](javascript:alert(1))\n\n```python\nimport os\n```\n\n"
                           "| a | b |\n|---|---|\n| 1 | 2 |\n")
    assert "<script>" not in html and "<img" not in html and 'href="javascript' not in html
    assert "&lt;script&gt;" in html
    assert '<span class="kn">import</span>' in html and "<table>" in html


def test_line_chart_breaks_lines_at_gaps_and_draws_marks() -> None:
    svg = line_chart("Sep", "desc", [0, 1, 2, 3, 4], [Series("s", [1.0, None, 2.0, 3.0, np.inf])],
                     "t", "d", [Mark(1.0, "d_safe", "danger")])
    assert svg.count("<polyline") == 2  # [1.0] and [2.0, 3.0]
    assert 'class="mark mark-danger"' in svg and "<title>Sep</title>" in svg
    assert "No data" in line_chart("x", "y", [], [Series("s", [])], "t", "d")


def test_bar_chart_has_a_bar_with_its_value_per_drone() -> None:
    svg = bar_chart("Path", "desc", [1.0, 2.5, 0.0], "drone", "m")
    assert svg.count('<rect class="bar"') == 3 and "drone 1: 2.50" in svg


def test_chart_text_is_escaped() -> None:
    svg = line_chart("<b>", "<i>", [0, 1], [Series("<s>", [0.0, 1.0])], "<x>", "y")
    assert "<b>" not in svg and "&lt;b&gt;" in svg and "<s>" not in svg


def test_output_keeps_head_and_tail() -> None:
    short = "hello\n"
    assert clipped_output(short) == (short, 0)
    long = "a" * OUTPUT_HEAD + "b" * 5000 + "c" * OUTPUT_TAIL
    text, cut = clipped_output(long)
    assert cut == 5000 and text.startswith("a" * OUTPUT_HEAD) and text.endswith("c" * OUTPUT_TAIL)
    assert "5000 characters left out" in text


def test_form_errors_by_field() -> None:
    errors = FormErrors()
    assert not errors and errors.of("x") is None
    errors.add("x", "first")
    errors.add("x", "second")
    errors.add(None, "general")
    assert errors and errors.of("x") == "first" and errors.general == ["general"]


class _State:
    class settings:  # noqa: N801 - stands in for Settings
        secret = b"k" * 32


def _flash_app() -> FastAPI:
    app = FastAPI()
    app.state.showlab = _State()

    @app.get("/set")
    def set_it(request: Request) -> Response:
        response = PlainTextResponse("ok")
        flash(request, response, "success", "Saved <3")
        return response

    @app.get("/show")
    def show(request: Request) -> Response:
        found, clear = pop_flashes(request)
        response = PlainTextResponse(repr(found))
        if clear:
            clear(response)
        return response

    return app


def test_a_flash_is_shown_once_and_a_forged_one_never() -> None:
    c = TestClient(_flash_app())
    c.get("/set")
    assert c.get("/show").text == "[{'kind': 'success', 'text': 'Saved <3'}]"
    assert c.get("/show").text == "[]"  # cleared by the page that showed it
    c.cookies.set(COOKIE, "WyJlcnJvciIsICJwd25lZCJd.0000")
    assert c.get("/show").text == "[]"
