"""CI grades every assignment's solution.py (full marks) and starter.py (not full marks)
through the real sandbox (bubblewrap, no fallback)."""

from __future__ import annotations

import functools

import numpy as np
import pytest

from planner.findings import Outcome
from planner.recording import DroneState
from server.grading.assignment import Scenario
from server.grading.grade import Graded, grade
from server.grading.loader import LoadedAssignment, load_assignments
from server.sim.config import LinkConfig
from tests.grading.conftest import ASSIGNMENTS, needs_bwrap

pytestmark = needs_bwrap
CATALOGUE = load_assignments(ASSIGNMENTS)
SLUGS = sorted(CATALOGUE.assignments)


@functools.cache
def graded(slug: str, script: str) -> Graded:
    loaded = CATALOGUE.assignments[slug]
    return grade(loaded, loaded.read(script), script, mode="bubblewrap")


def failures(g: Graded) -> list[str]:
    return [f"{s.name}: {c.name}: {c.message}" for s in g.result.scenarios for c in s.criteria
            if not c.passed]


def test_the_course_has_its_four_phases():
    assert {"lit_shape", "grid_to_ring", "crossing_swap", "link_dropouts"} <= set(SLUGS)
    assert not CATALOGUE.errors


@pytest.mark.parametrize("slug", SLUGS)
def test_the_solution_gets_full_marks(slug):
    g = graded(slug, "solution.py")
    assert g.result.full_marks, failures(g)
    assert g.result.score == g.result.max_score == 100
    assert "bubblewrap" in g.result.isolation


@pytest.mark.parametrize("slug", SLUGS)
def test_the_starter_runs_but_does_not_get_full_marks(slug):
    g = graded(slug, "starter.py")
    assert 0 < g.result.score < g.result.max_score
    assert {s.name for s in g.result.scenarios} == {
        s.name for s in CATALOGUE.assignments[slug].spec.scenarios}


@pytest.mark.parametrize("slug", [s for s in SLUGS
                                  if "makespan_m" in CATALOGUE.assignments[s].spec.reference])
def test_the_reference_makespan_is_the_solutions(slug):
    """The YAML's reference comes from grading solution.py: it must not drift from it."""
    reference = CATALOGUE.assignments[slug].spec.reference["makespan_m"]
    flown = [r.report.makespan_m for r in graded(slug, "solution.py").runs.values()]
    assert all(abs(m - reference) <= 0.05 * reference for m in flown), (reference, flown)


def test_greedy_fails_the_crossing_swap_on_p_coll_and_min_sum_squares_passes():
    def safe(script: str) -> list[bool]:
        return [next(c.passed for c in s.criteria if c.name == "safe")
                for s in graded("crossing_swap", script).result.scenarios]
    assert safe("starter.py") == [False, False]
    assert safe("solution.py") == [True, True]


def test_a_script_stopped_by_the_lossy_link_leaves_no_drone_in_the_air_unscored():
    g = graded("link_dropouts", "starter.py")
    stopped = [s for s in g.result.scenarios if s.outcome is Outcome.ERROR]
    assert {s.kind for s in stopped} >= {"test"}
    for s in stopped:
        run = g.runs[s.name]
        assert "LinkLostError" in s.message
        codes = [w.code for w in run.report.warnings]
        assert "auto_landed" in codes and "not_landed" not in codes
        assert np.all(run.recording.state[-1] == DroneState.LANDED)
        landed = next(c for c in s.criteria if c.name == "landed")
        assert landed.passed and landed.points == landed.max_points
        assert s.points < s.max_points  # scored as flown: the ring was never shown


def test_scores_count_the_hidden_test_scenarios():
    r = graded("link_dropouts", "starter.py").result
    tests = [s.points for s in r.scenarios if s.kind == "test"]
    assert r.counted == "test" and r.score == pytest.approx(np.mean(tests)) == r.test_score
    assert r.validation_score is not None
    assert sum(c.points for c in r.criteria) == pytest.approx(r.score)


def test_drones_in_failsafe_land_and_the_show_is_scored_as_flown():
    """Long loss bursts against a short failsafe timeout: drones fail safe mid-show; the
    solution carries on without them, they land by themselves, and the rubric scores it."""
    loaded = CATALOGUE.assignments["link_dropouts"]
    burst = Scenario(name="blackout", kind="test", seed=4, link=LinkConfig(
        loss_prob=0.3, latency_s=0.05, max_retries=1, loss_model="gilbert_elliott",
        burst_length_packets=200, failsafe_timeout_s=0.5))
    harsh = LoadedAssignment(loaded.slug, loaded.folder,
                             loaded.spec.model_copy(update={"scenarios": [burst]}))
    g = grade(harsh, loaded.read("solution.py"), "solution.py", mode="bubblewrap")
    (s,) = g.result.scenarios
    run = g.runs["blackout"]
    codes = [w.code for w in run.report.warnings]
    assert "failsafe" in codes and "not_landed" not in codes
    assert np.all(run.recording.state[-1] == DroneState.LANDED)
    by_name = {c.name: c for c in s.criteria}
    assert by_name["landed"].passed and not by_name["ring"].passed
    assert 0 < s.points < s.max_points
