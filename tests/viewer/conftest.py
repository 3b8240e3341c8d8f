"""Fixtures of the viewer tests: synthetic shows, and headless Chromium for the browser tests.

Chromium is Debian's ``/usr/bin/chromium`` driven by Playwright (never ``playwright install``);
WebGL renders through SwiftShader. Each test gets a fresh page in a fresh user-data-dir.
"""

from __future__ import annotations

import os
import shutil
from collections.abc import Iterator
from pathlib import Path

import pytest

CHROMIUM = "/usr/bin/chromium"
CHROMIUM_ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
                 "--disable-component-update", "--disable-sync", "--no-first-run",
                 "--disable-quic"]
VIEWPORT = {"width": 1000, "height": 700}


@pytest.fixture
def browser_page(tmp_path: Path) -> Iterator:
    """A Playwright page in a fresh headless Chromium profile.

    Without Chromium the browser tests skip on a laptop but fail in CI (``CI`` set), where
    ``scripts/test.sh`` installs it: a browser test must never pass by not running there.
    """
    if shutil.which(CHROMIUM) is None:
        if os.environ.get("CI"):
            pytest.fail(f"{CHROMIUM} is not installed; scripts/test.sh installs it as root")
        pytest.skip(f"{CHROMIUM} is not installed")
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        context = p.chromium.launch_persistent_context(
            str(tmp_path / "chromium-profile"), executable_path=CHROMIUM, headless=True,
            args=CHROMIUM_ARGS, viewport=VIEWPORT, device_scale_factor=1)
        try:
            page = context.new_page()
            page.console_messages = []  # type: ignore[attr-defined]
            page.on("console", lambda m: page.console_messages.append(m.text))
            yield page
        finally:
            context.close()
