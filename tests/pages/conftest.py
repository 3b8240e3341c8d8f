"""Fixtures of the page tests: one seeded, graded app per module (tests/pages/site.py)."""

from __future__ import annotations

from collections.abc import Iterator

import pytest

from tests.pages.site import Site, make_site


@pytest.fixture(scope="module")
def site(tmp_path_factory) -> Iterator[Site]:
    made = make_site(tmp_path_factory.mktemp("pages"))
    yield made
    made.app.state.showlab.engine.dispose()
