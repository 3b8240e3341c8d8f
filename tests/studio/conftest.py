"""Fixtures of the studio and show builder tests: one real course server (``showlab serve``
on a loopback port, the seeded population of tests/server/seed.py) per module, and API clients
of two students of the same course (``stu_a``, ``stu_a2``)."""

from __future__ import annotations

from collections.abc import Iterator

import httpx
import pytest

from tests.server.live import LiveServer, seeded_server
from tests.server.seed import PASSWORD, World


@pytest.fixture(scope="module")
def world(tmp_path_factory) -> Iterator[tuple[LiveServer, World]]:
    with seeded_server("sqlite", tmp_path_factory.mktemp("studio")) as made:
        yield made


@pytest.fixture(scope="module")
def alice(world) -> Iterator[httpx.Client]:
    with world[0].token_client("stu_a", PASSWORD) as c:
        yield c


@pytest.fixture(scope="module")
def bob(world) -> Iterator[httpx.Client]:
    with world[0].token_client("stu_a2", PASSWORD) as c:
        yield c
