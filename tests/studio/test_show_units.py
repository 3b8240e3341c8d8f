"""In-process checks of the show builder's parts: LED groups, a job left behind by a stopped
server, and the assignment format's ``accepts``."""

from __future__ import annotations

import numpy as np
import pytest
import yaml
from pydantic import ValidationError

from server.db.models import Job, JobStatus
from server.grading.assignment import Assignment
from server.settings import REPO_ASSIGNMENTS
from server.shows import jobs
from server.shows.planning import group_mask
from server.shows.spec import Group


def test_groups_slice_the_formation_box_along_the_axis() -> None:
    points = np.array([[x, 0.0, z] for x in (0, 1, 2, 3) for z in (10, 20)], dtype=float)
    thirds = [group_mask(points, Group(axis="x", parts=3, part=k)) for k in range(3)]
    assert [points[m, 0].tolist() for m in thirds] == [[0, 0], [1, 1], [2, 2, 3, 3]]
    assert group_mask(points, Group(axis="z", parts=2, part=1)).tolist() == [False, True] * 4
    assert group_mask(points, None).all()
    flat = group_mask(points[:, [1, 1, 2]], Group(axis="x", parts=2, part=0))
    assert flat.all()                               # no extent along the axis: all in part 0


def test_a_drone_on_the_cut_goes_above_it_whatever_the_rounding() -> None:
    points = np.array([[-1.0, 0, 0], [1e-12, 0, 0], [-1e-12, 0, 0], [1.0, 0, 0]])
    assert group_mask(points, Group(axis="x", parts=2, part=1)).tolist() == [False, True,
                                                                             True, True]


def test_a_group_part_must_exist() -> None:
    with pytest.raises(ValidationError, match="part 3 does not exist: parts are 0 to 2"):
        Group(axis="x", parts=3, part=3)


@pytest.mark.parametrize("status", [JobStatus.QUEUED, JobStatus.RUNNING])
def test_a_job_no_thread_of_this_server_runs_is_failed_when_read(status) -> None:
    job = Job(id=10**9, kind=jobs.KIND, status=status, total=1)
    assert jobs.refresh(job).status == JobStatus.FAILED and job.error == jobs.STOPPED
    done = Job(id=10**9 + 1, kind=jobs.KIND, status=JobStatus.DONE, total=1)
    assert jobs.refresh(done).status == JobStatus.DONE and done.error is None


def test_assignments_accept_scripts_unless_they_say_shows_too() -> None:
    base = yaml.safe_load((REPO_ASSIGNMENTS / "crossing_swap" / "assignment.yaml").read_text())
    assert Assignment.model_validate(base).accepts == ["script"]
    assert Assignment.model_validate({**base, "accepts": ["script", "show"]}).accepts == [
        "script", "show"]
    with pytest.raises(ValidationError, match="accepts"):
        Assignment.model_validate({**base, "accepts": ["video"]})
