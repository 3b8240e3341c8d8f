"""Headless Chromium for the browser tests (a pytest plugin, loaded by tests/conftest.py).

Chromium is Debian's ``/usr/bin/chromium`` driven by Playwright (never ``playwright install``);
WebGL renders through SwiftShader. One Chromium runs per test module (starting one costs
about 3 s, a browser context under 1 s); each test gets a page in a fresh browser context,
which shares no cookies, storage or cache with any other test's.

The browser is module-scoped, not session-scoped, on purpose: while Playwright's sync API is
active, ``asyncio.run()`` in the main thread fails ("cannot be called from a running event
loop"), so it must not outlive the browser tests' own modules.
"""

from __future__ import annotations

import os
import shutil
from collections.abc import Iterator

import pytest

CHROMIUM = "/usr/bin/chromium"
CHROMIUM_ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
                 "--disable-component-update", "--disable-sync", "--no-first-run",
                 "--disable-quic"]
VIEWPORT = {"width": 1000, "height": 700}


@pytest.fixture(scope="module")
def chromium() -> Iterator:
    """A headless Chromium (Playwright ``Browser``) for the tests of one module.

    Without Chromium the browser tests skip on a laptop but fail in CI (``CI`` set), where
    ``scripts/test.sh`` installs it: a browser test must never pass by not running there.
    """
    if shutil.which(CHROMIUM) is None:
        if os.environ.get("CI"):
            pytest.fail(f"{CHROMIUM} is not installed; scripts/test.sh installs it as root")
        pytest.skip(f"{CHROMIUM} is not installed")
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=CHROMIUM, headless=True,
                                    args=CHROMIUM_ARGS)
        try:
            yield browser
        finally:
            browser.close()


@pytest.fixture
def browser_page(chromium) -> Iterator:  # noqa: ANN001 - Playwright's Browser
    """A Playwright page (``VIEWPORT``, scale 1) in a fresh browser context of its own; the
    page's console lines collect in ``page.console_messages``."""
    context = chromium.new_context(viewport=VIEWPORT, device_scale_factor=1)
    try:
        page = context.new_page()
        page.console_messages = []  # type: ignore[attr-defined]
        page.on("console", lambda m: page.console_messages.append(m.text))
        yield page
    finally:
        context.close()
