"""Fixtures of the live-session tests: one seeded in-process course server per module."""

from __future__ import annotations

import pytest

from tests.live.server import in_process_server


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    with in_process_server(tmp_path_factory.mktemp("live")) as s:
        yield s
