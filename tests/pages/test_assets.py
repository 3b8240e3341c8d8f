"""What the pages serve: nothing loads from the internet, every vendored file has its
licence beside it, every template and static file the pages name exists."""

from __future__ import annotations

import re
from pathlib import Path

from server.pages.templating import STATIC_DIR, TEMPLATES_DIR, WEB_DIR

#: An address a browser would fetch: src=/href= attributes, CSS url(), JS import/fetch.
EXTERNAL = re.compile(r"""(?:src|href|action)\s*=\s*["']?\s*(?:https?:)?//"""
                      r"""|url\(\s*["']?\s*(?:https?:)?//"""
                      r"""|(?:import|fetch)\s*\(?\s*["'](?:https?:)?//""", re.IGNORECASE)
LICENCE_NAMES = ("LICENSE", "LICENSE.txt", "LICENSE.md", "LICENCE")


def served_files() -> list[Path]:
    return [p for p in WEB_DIR.rglob("*") if p.is_file() and p.name not in LICENCE_NAMES]


def test_no_page_or_static_file_loads_from_the_internet() -> None:
    found = [f"{p.relative_to(WEB_DIR)}: {m.group(0)}" for p in served_files()
             for m in EXTERNAL.finditer(p.read_text(encoding="utf-8", errors="replace"))]
    assert not found, "\n".join(found)


def test_the_external_address_check_catches_each_form() -> None:
    for text in ('<script src="https://cdn.example/x.js">', "<link href='//cdn.example/a.css'>",
                 "body { background: url( https://x.example/a.png) }",
                 'import("https://esm.example/m.js")', '<form action="http://x.example">'):
        assert EXTERNAL.search(text), text
    assert not EXTERNAL.search('<a href="/docs">  // see https://example.org in a comment')


def test_every_vendored_package_is_pinned_with_its_licence() -> None:
    vendor = STATIC_DIR / "vendor"
    packages = [p for p in vendor.iterdir() if p.is_dir()]
    assert packages
    for package in packages:
        assert re.fullmatch(r"[a-z0-9.-]+-\d+\.\d+\.\d+", package.name), package.name
        assert any((package / name).exists() for name in LICENCE_NAMES), package.name


def test_every_static_file_a_template_names_exists() -> None:
    named = {m for p in TEMPLATES_DIR.glob("*.html")
             for m in re.findall(r"static\('([^']+)'\)", p.read_text())}
    assert named
    missing = [n for n in named if not (STATIC_DIR / n).is_file()]
    assert not missing, missing
