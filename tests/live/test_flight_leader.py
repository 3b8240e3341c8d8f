"""A live scenario session of an assignment with a scripted leader flies that leader, as
the grader does (server.runner.leader): the session's host holds the leader's pilot and
refuses the script's commands to it."""

from __future__ import annotations

from client_api.protocol import Hello, Reply
from server.grading.loader import load_assignment
from server.sessions.flight import Flight, FlightPlan
from server.settings import REPO_ASSIGNMENTS


def test_a_scenario_session_of_a_led_assignment_flies_its_leader(tmp_path) -> None:
    loaded = load_assignment(REPO_ASSIGNMENTS / "follower_law")
    scenario = next(s for s in loaded.spec.scenarios if s.kind == "validation")
    plan = FlightPlan(loaded.spec.engine_config(scenario), "law.py", False, tmp_path,
                      loaded, scenario.name)
    flight = Flight(plan, lambda *frame: None)
    assert flight.host.pilot is not None
    assert flight.host.pilot.path == loaded.spec.leader
    info = Reply.model_validate_json(flight.host.handle(Hello().model_dump_json().encode())).show
    assert info.scripted_drones.keys() == {loaded.spec.leader.drone}
