"""The follower-law assignment: formation.* measured from hand-made recordings, the spec's
leader and obstacle fields (actionable errors, the other assignments unchanged), and the
solution against the starter through the real sandbox."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from planner.recording import DroneState, Recording
from server.grading.follow_check import check_following
from server.grading.loader import load_assignment
from server.runner.leader import LeaderPath
from tests.grading.conftest import ASSIGNMENTS, needs_bwrap
from tests.grading.test_assignments import CATALOGUE, graded
from tests.grading.test_loader import GOOD, problems, write

#: Leader 0 from (0, 0, 4) 8 m east at 2 m/s from 1 s: arrives at 5 s, holds to 7 s.
LEAD = LeaderPath(drone=0, path_m=[(8.0, 0.0, 4.0)], speed_mps=2.0, depart_s=1.0, hold_s=2.0,
                  slots_m=[(-2.0, 0.0, 0.0), (0.0, 2.0, 0.0)])
HOME = np.zeros(3)


def recording(follower_error_m: np.ndarray, crashed_at: int | None = None) -> Recording:
    """Samples every 0.5 s from 0 to 8 s; the leader at its reference; followers
    ``follower_error_m`` (T, 2) m east of their slots."""
    t = np.arange(17) * 0.5
    leader, _ = LEAD.reference(HOME, t)
    pos = np.zeros((t.size, 3, 3))
    pos[:, 0] = leader
    pos[:, 1:] = leader[:, None] + np.asarray(LEAD.slots_m)
    pos[:, 1:, 0] += follower_error_m
    state = np.full((t.size, 3), DroneState.FLYING, dtype=np.uint8)
    if crashed_at is not None:
        state[crashed_at:, 2] = DroneState.CRASHED
    return Recording(t=t, pos=pos, vel=np.zeros_like(pos), led=np.zeros((t.size, 3, 3),
                     np.uint8), state=state)


def test_errors_are_distances_from_the_slots_over_the_leaders_flight_only():
    err = np.zeros((17, 2))
    err[0, 0] = 50.0          # before the leader sets off (0 s): not counted
    err[4, 1] = 3.0           # at 2 s, in flight
    err[16, 0] = 50.0         # at 8 s, after the hold: not counted
    r = check_following(recording(err), LEAD, HOME, 0.5)
    flight = 13               # samples 1.0 .. 7.0 s
    assert r.max_error_m == pytest.approx(3.0)
    assert r.mean_error_m == pytest.approx(3.0 / (2 * flight))
    assert r.completed and r.settle_s == 0.0 and r.final_error_m == pytest.approx(0.0)


def test_completion_is_the_first_sample_of_the_hold_with_every_follower_in_its_slot():
    err = np.zeros((17, 2))
    err[:12, 1] = 0.8         # drone 2 is 0.8 m off until 5.5 s (tolerance 0.5 m)
    r = check_following(recording(err), LEAD, HOME, 0.5)
    assert r.completed and r.settle_s == pytest.approx(1.0)   # 6.0 s, the leader arrived at 5
    late = np.full((17, 2), 0.8)
    r = check_following(recording(late), LEAD, HOME, 0.5)
    assert not r.completed and r.settle_s is None and r.final_error_m == pytest.approx(0.8)


def test_a_crashed_follower_never_completes_the_formation():
    r = check_following(recording(np.zeros((17, 2)), crashed_at=3), LEAD, HOME, 0.5)
    assert not r.completed and r.max_error_m == pytest.approx(0.0)


# ------------------------------------------------------------------ the spec
LEADER = """\
leader:
  drone: 0
  path_m: [[20.0, 0.0, 5.0]]
  speed_mps: 2.0
  slots_m: [[-2.0, 0.0, 0.0], [-2.0, 2.0, 0.0], [-4.0, 0.0, 0.0]]
"""
FORMATION = """\
  - name: kept
    weight: 10
    check: formation.mean_error_m <= 1.0
"""


def test_a_leader_reaches_the_runner_and_a_field_the_scenarios_simulator(tmp_path: Path):
    text = GOOD.replace("    link: {loss_prob: 0.1}\n", "    link: {loss_prob: 0.1}\n    "
                        "obstacle_field: {seed: 3, count: 2, area_m: [[-20, 10], [20, 30]]}\n")
    a = load_assignment(write(tmp_path / "lead", text + FORMATION + LEADER))
    assert a.spec.leader.drone == 0 and a.spec.leader.slots_m[2] == (-4.0, 0.0, 0.0)
    calm, lossy = (a.spec.engine_config(s) for s in a.spec.scenarios)
    assert calm.world_obstacles == () and len(lossy.world_obstacles) == 2


def test_the_other_assignments_load_unchanged():
    others = {s: a for s, a in CATALOGUE.assignments.items() if s != "follower_law"}
    assert len(others) >= 4 and not CATALOGUE.errors
    assert all(a.spec.leader is None for a in others.values())
    assert all(s.obstacle_field is None for a in others.values() for s in a.spec.scenarios)


@pytest.mark.parametrize(("change", "wanted"), [
    (("drone: 0", "drone: 7"), "leader.drone: drone 7 is not in a show of 4 drones (ids 0 to 3)"),
    (("[-4.0, 0.0, 0.0]]", "]"), "leader.slots_m: 2 slots for 3 followers: give one per "
                                 "drone but the leader"),
    (("speed_mps: 2.0", "speed_mps: 12.0"), "leader.speed_mps: 12 m/s is above the horizontal "
                                            "speed limit (8 m/s)"),
    (("[[20.0, 0.0, 5.0]]", "[[20.0, 0.0, 0.0]]"), "the first waypoint's height (z) is the "
                                                   "take-off altitude"),
])
def test_a_bad_leader_is_named_with_its_line(tmp_path: Path, change, wanted):
    found = problems(tmp_path, GOOD + FORMATION + LEADER.replace(*change))
    assert any(wanted in p for p in found), found


def test_a_field_across_the_leaders_path_is_refused_with_the_obstacle_and_the_time(tmp_path):
    field = ("    obstacle_field: {seed: 1, count: 1, area_m: [[9, -1], [11, 1]], "
             "radius_m: [0.5, 0.6]}\n")
    text = GOOD.replace("    link: {loss_prob: 0.1}\n", "    link: {loss_prob: 0.1}\n" + field)
    (found,) = problems(tmp_path, text + FORMATION + LEADER)
    assert found.startswith("17: scenarios[1].obstacle_field: the leader's path passes")
    assert "obstacle 0 (field-0)" in found and "leader.clearance_m (1 m)" in found
    assert "another seed" in found


def test_formation_fields_without_a_leader_are_refused(tmp_path: Path):
    (found,) = problems(tmp_path, GOOD + FORMATION)
    assert "'formation.mean_error_m' measures the followers behind a scripted leader: this " \
           "assignment has no 'leader'" in found


# ------------------------------------------------------------------ graded in the sandbox
@needs_bwrap
@pytest.mark.parametrize("kind", ["validation", "test"])
def test_the_solution_keeps_the_diamond_and_the_starter_crashes_into_the_field(kind):
    assert (ASSIGNMENTS / "follower_law").is_dir()
    solution = [s for s in graded("follower_law", "solution.py").result.scenarios
                if s.kind == kind]
    starter = [s for s in graded("follower_law", "starter.py").result.scenarios
               if s.kind == kind]
    assert solution and all(s.points == s.max_points for s in solution)
    assert np.mean([s.points for s in starter]) < 50
    for s in starter:
        by_name = {c.name: c for c in s.criteria}
        assert not by_name["no-obstacle-collisions"].passed
        assert not by_name["completed"].passed
        assert by_name["script-ok"].passed  # it ran to its end: it is poor, not broken
