"""Suite-wide reporting: where the suite's time goes, per test file (setup, call and
teardown summed), printed after the run so CI logs show what to trim. Loads the suite's
shared fixture plugins (tests/browser.py: headless Chromium)."""

from __future__ import annotations

from collections import defaultdict

import pytest

pytest_plugins = ["tests.browser"]

#: Seconds per test file, summed over its tests' phases (filled as tests report).
_FILE_SECONDS: defaultdict[str, float] = defaultdict(float)
#: How many of the slowest files the summary lists.
SLOWEST_FILES = 25


def pytest_runtest_logreport(report: pytest.TestReport) -> None:
    _FILE_SECONDS[report.nodeid.split("::", 1)[0]] += report.duration


def pytest_terminal_summary(terminalreporter) -> None:  # noqa: ANN001 - pytest's reporter
    if len(_FILE_SECONDS) < 2:
        return
    total = sum(_FILE_SECONDS.values())
    terminalreporter.section(f"slowest {SLOWEST_FILES} test files (of {total:.0f} s)")
    ranked = sorted(_FILE_SECONDS.items(), key=lambda item: -item[1])[:SLOWEST_FILES]
    for path, seconds in ranked:
        terminalreporter.write_line(f"{seconds:8.1f}s {100 * seconds / total:5.1f}%  {path}")
