"""An assignment's obstacles reach the simulator of every scenario, a rubric may check the
clearance, and an obstacle on the home grid is a problem named in the file."""

from __future__ import annotations

from pathlib import Path

from planner.obstacles import Cylinder
from server.grading.loader import load_assignment
from tests.grading.test_loader import GOOD, problems, write

TOWER = """\
obstacles:
  - {kind: cylinder, name: tower, centre_m: [12.0, 0.0], radius_m: 1.0, height_m: 30.0}
"""
CLEAR = """\
  - name: clear-of-the-tower
    weight: 10
    check: min_obstacle_clearance_m >= 1.0
"""


def test_the_obstacles_go_to_every_scenario_and_the_rubric_may_check_the_clearance(
        tmp_path: Path):
    a = load_assignment(write(tmp_path / "tower", GOOD + CLEAR + TOWER))
    tower = Cylinder(name="tower", centre_m=(12.0, 0.0), radius_m=1.0, height_m=30.0)
    assert a.spec.obstacles == (tower,)
    assert [a.spec.engine_config(s).world_obstacles for s in a.spec.scenarios] == [(tower,)] * 2
    assert a.spec.rubric[-1].parsed.field == "min_obstacle_clearance_m"


def test_an_obstacle_on_the_home_grid_is_a_problem_of_every_scenario(tmp_path: Path):
    on_grid = TOWER.replace("[12.0, 0.0]", "[1.0, 1.0]")
    found = problems(tmp_path, GOOD + on_grid)
    assert len(found) == 2 and all("obstacle 0 (tower) stands on the home grid" in p
                                   for p in found)
