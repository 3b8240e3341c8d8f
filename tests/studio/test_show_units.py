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


def test_each_group_gets_its_own_effect_in_the_plan_its_files_and_the_flown_script(
        tmp_path) -> None:
    """Two groups keyed at the same time, west blinking red and east pulsing blue: the plan
    keeps both effects, its recording and Skybrush CSV show them, and the generated script,
    flown in the simulator, shows them too."""
    import csv
    import io
    import zipfile

    from planner.formations import ring
    from planner.io import export_skybrush_csv
    from planner.leds import BLINK, PULSE
    from server.shows.planning import plan_builder
    from server.shows.spec import ShowIn
    from server.sim.config import EngineConfig
    from tests.runner.conftest import embedded_recording

    halves = [{"axis": "x", "parts": 2, "part": k} for k in (0, 1)]
    spec = ShowIn(name="fx", steps=[{"formation_id": 1, "hold_s": 4, "leds": [
        {"t_s": 1, "color": [255, 0, 0], "effect": "blink", "group": halves[0]},
        {"t_s": 1, "color": [0, 0, 255], "effect": "pulse", "group": halves[1]}]}])
    planned = plan_builder(spec, [ring(8, 2.4, center_m=(0.0, 0.0, 10.0))])
    plan = planned.plan
    t_key = plan.meta["formation_times_s"][0] + 1
    key = int(np.flatnonzero(np.isclose(plan.led_times, t_key))[-1])
    west = group_mask(plan.state_at(np.array([t_key]))[0][0], Group(**halves[0]))
    assert west.sum() == 3
    codes = plan.effect_codes()[key]
    assert (codes[west] == BLINK).all() and (codes[~west] == PULSE).all()

    rec = planned.recording
    k = int(np.argmin(np.abs(rec.t - (t_key + 0.75))))   # blink off, pulse at half
    assert (rec.led[k, west] == 0).all()
    assert (rec.led[k, ~west] == [0, 0, 128]).all()
    zipped = export_skybrush_csv(rec, tmp_path / "show.zip")
    with zipfile.ZipFile(zipped) as z:
        first_west = sorted(z.namelist(), key=lambda n: int("".join(filter(str.isdigit, n))))[
            int(np.flatnonzero(west)[0])]
        rows = list(csv.reader(io.StringIO(z.read(first_west).decode())))[1:]
    row = next(r for r in rows if int(r[0]) == round(rec.t[k] * 1000))
    assert [int(v) for v in row[4:7]] == [0, 0, 0]

    assert planned.script.count("effect='blink'") >= 3
    assert planned.script.count("effect='pulse'") >= 5
    config = EngineConfig(n_drones=8, fidelity="kinematic", time_limit_s=plan.duration_s + 30)
    flown = embedded_recording(planned.script, config, tmp_path)
    window = (flown.t > t_key + 0.3) & (flown.t < t_key + 2.9)
    west_seen = {tuple(c) for c in flown.led[window][:, west].reshape(-1, 3).tolist()}
    east_blue = flown.led[window][:, ~west]
    assert west_seen == {(255, 0, 0), (0, 0, 0)}                 # blinking red
    assert (east_blue[..., :2] == 0).all() and len(np.unique(east_blue[..., 2])) > 10
