"""Fixtures of the watch tests: the course server in this process with a registry whose views
stop soon after their last watcher, and one registered show fed by the test."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import pytest

from server.watch.host import LiveHost
from server.watch.registry import WatchRegistry
from tests.watch.course import CourseServer, course_server
from tests.watch.feeds import FrameFeed

#: Idle stop of the test registry's views, s.
TEST_IDLE_STOP_S = 0.5


@pytest.fixture
def course(tmp_path: Path) -> Iterator[CourseServer]:
    with course_server(tmp_path / "data", WatchRegistry(idle_stop_s=TEST_IDLE_STOP_S)) as c:
        yield c


@pytest.fixture
def feed() -> FrameFeed:
    return FrameFeed(6)


@pytest.fixture
def live(course: CourseServer, feed: FrameFeed) -> LiveHost:
    """Session ``s1`` of ``owner`` in the course, registered (not yet watched)."""
    return course.registry.register(feed.show("s1", course.user_ids["owner"],
                                              course.course_id))
