"""report.json: building, schema, atomic writing and the summary."""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np
import pytest

from planner.limits import ScoringParams
from planner.recording import DroneState, Event, EventKind
from planner.report import Report, build_report, schema_markdown
from tests.planner.test_collision import recording_from

ROOT = Path(__file__).resolve().parents[2]


def crossing_show():
    """Four drones, 10 s at 10 Hz: 0 and 1 cross 0.8 m apart between samples at t = 5.05 s;
    2 collides with 3 at t = 8 s and both crash; all have targets, 0 misses its target."""
    t = np.arange(101) / 10.0
    pos = np.zeros((101, 4, 3))
    pos[:, 0] = np.column_stack([t - 5.05, 0 * t, 0 * t + 10])
    pos[:, 1] = np.column_stack([0 * t, t - 5.05, 0 * t + 10.8])
    pos[:, 2] = np.column_stack([0 * t + 30, 0 * t, 0 * t + 10])
    pos[:, 3] = np.column_stack([0 * t + 30, 8.0 - np.minimum(t, 8.0), 0 * t + 10])
    state = np.full((101, 4), DroneState.FLYING)
    state[t > 8.0, 2:] = DroneState.CRASHED
    targets = pos[-1].copy()
    targets[0] += [2.0, 0, 0]
    events = [Event(EventKind.COLLISION, 8.0, (2, 3)), Event(EventKind.CRASH, 8.0, (2, 3))]
    link = {"sent": np.array([10, 12, 9, 9]), "lost": np.array([1, 0, 2, 0]),
            "failed": np.array([0, 0, 1, 0]), "latency_mean_s": np.array([0.02, 0.04, 0.02,
                                                                          0.04])}
    return recording_from(t, pos, state=state, targets=targets, events=events, link=link)


def test_report_of_a_show_with_a_near_miss_a_collision_and_a_straggler():
    report = build_report(crossing_show())
    assert report.drones == 4 and report.samples == 101
    assert report.duration_s == pytest.approx(10.0)
    assert report.collisions == 1 and report.crashed == [2, 3]
    assert report.min_separation_m == pytest.approx(0.0, abs=1e-6)
    assert report.min_separation_pair == (2, 3)
    assert report.max_p_coll == 1.0 and not report.p_coll_ok
    assert report.max_p_coll_gaussian == pytest.approx(1.0)
    assert report.completed is False and report.not_completed == [0, 2, 3]
    pairs = [h.pair for h in report.hotspots]
    assert pairs == [(2, 3), (0, 1)] and report.hotspots_total == 2
    near_miss = report.hotspots[1]
    assert near_miss.distance_m == pytest.approx(0.8, abs=1e-5)
    assert near_miss.t_s == pytest.approx(5.05, abs=1e-6)
    assert near_miss.place_m == pytest.approx((0.0, 0.0, 10.4), abs=1e-5)
    assert report.makespan_m == pytest.approx(10.0, abs=1e-4)
    assert report.link == {"sent": 40.0, "lost": 3.0, "failed": 1.0,
                           "latency_mean_s": pytest.approx(0.03)}
    assert report.params.required_separation_m == pytest.approx(1.644, abs=1e-3)
    assert "capped" in report.params.seed_model_note
    assert len(report.timeline.t_s) == 101


def test_parameters_change_the_verdict():
    rec = crossing_show()
    rec.state[:] = DroneState.FLYING
    rec.pos[:, 3, 1] = 8.0  # no collision now: the closest pair is the 0.8 m near miss
    rec.events.clear()
    assert not build_report(rec).p_coll_ok
    lenient = ScoringParams(d_safe_m=0.3, sigma_m=0.02)
    report = build_report(rec, lenient)
    assert report.p_coll_ok and report.max_p_coll < 1e-9
    assert report.params.d_safe_m == 0.3


def test_report_json_round_trips_and_validates_against_its_schema(tmp_path):
    report = build_report(crossing_show())
    path = report.write(tmp_path / "report.json")
    data = json.loads(path.read_text())
    assert Report.model_validate(data) == report
    schema = Report.model_json_schema()
    for name in schema["required"]:
        assert name in data
    for name in ("drones", "duration_s", "makespan_m", "mission_time_s", "total_distance_m",
                 "min_separation_m", "min_separation_pair", "max_p_coll",
                 "max_p_coll_gaussian", "p_coll_ok", "collisions", "completed",
                 "not_completed", "hotspots", "timeline", "params"):
        assert name in schema["properties"] and name in data


def test_write_is_atomic_and_leaves_no_partial_file(tmp_path, monkeypatch):
    report = build_report(crossing_show())
    path = tmp_path / "report.json"
    path.write_text("old")

    def broken(*args, **kwargs):
        raise RuntimeError("disk full")

    monkeypatch.setattr(Report, "model_dump_json", broken)
    with pytest.raises(RuntimeError):
        report.write(path)
    assert path.read_text() == "old"
    assert os.listdir(tmp_path) == ["report.json"]


def test_summary_names_the_verdict_the_closest_pair_and_the_link():
    text = "\n".join(build_report(crossing_show()).summary_lines())
    assert "drones: 4" in text and "collisions: 1" in text
    assert "FAIL" in text and "drones 2 and 3" in text
    assert "3 packets lost" in text and "off target" in text


def test_summary_numbers_read_as_a_person_writes_them():
    rec = crossing_show()
    rec.state[-1, 3] = DroneState.FLYING  # only drone 2 ends crashed
    text = "\n".join(build_report(rec).summary_lines())
    assert "(1 drone crashed: 2)" in text and "drone(s)" not in text
    assert "completion: 2 drones off target (drones 0 and 2)" in text
    assert "closest approach: 0.00 m" in text and "longest flight 10.0 m" in text
    assert "makespan" not in text and "1 command failed" in text
    far = crossing_show()
    far.pos[:, 1, 2] += 40.0  # the near miss is now 40 m away ...
    far.pos[:, 3, 0] += 9.0  # ... and 2 and 3 never meet: closest 9 m, P_gauss ~ 1e-45000
    far.events.clear()
    far.state[:] = DroneState.FLYING
    report = build_report(far)
    assert report.log10_max_p_coll_gaussian < -300
    line = next(x for x in report.summary_lines() if x.startswith("max P_coll"))
    assert line.endswith("Gaussian model: < 1e-300") and "PASS" in line
    assert "hotspots: none" in report.summary_lines()


def test_hotspots_are_ordered_by_severity_and_labelled_by_class():
    report = build_report(crossing_show())
    assert [(h.pair, h.severity) for h in report.hotspots] == [((2, 3), "collision"),
                                                               ((0, 1), "below_d_safe")]
    assert report.hotspots[0].describe().startswith("collision: drones 2 and 3")
    assert report.hotspots[1].describe().startswith("closer than d_safe: drones 0 and 1")


def test_parked_drones_on_a_tight_home_grid_are_no_risk():
    # Nine drones parked 1 m apart (closer than d_safe) for 2 s, then drone 4 takes off
    # straight up: the grid neither fails the show nor makes hotspots; the climb past its
    # neighbours does.
    t = np.arange(0, 4.01, 0.1)
    grid = np.array([[x, y, 0.0] for x in range(3) for y in range(3)], dtype=float)
    pos = np.repeat(grid[None], t.size, axis=0)
    pos[:, 4, 2] = np.maximum(0.0, t - 2.0) * 2.0
    state = np.full((t.size, 9), DroneState.LANDED)
    state[t >= 2.0, 4] = DroneState.FLYING
    report = build_report(recording_from(t, pos, state=state))
    assert {h.pair for h in report.hotspots} == {(1, 4), (3, 4), (4, 5), (4, 7), (0, 4),
                                                 (2, 4), (4, 6), (4, 8)}
    assert report.min_separation_m == pytest.approx(1.0) and 4 in report.min_separation_pair
    parked = recording_from(t, np.repeat(grid[None], t.size, axis=0),
                            state=np.full((t.size, 9), DroneState.LANDED))
    quiet = build_report(parked)
    assert quiet.hotspots == [] and quiet.p_coll_ok and quiet.min_separation_m is None


def _codes(report):
    return [w.code for w in report.warnings]


def test_script_outcome_is_read_from_both_meta_forms_and_absent_for_a_plan():
    rec = crossing_show()
    assert build_report(rec).script is None
    rec.meta["script"] = {"name": "show.py", "outcome": "error",
                          "message": "ZeroDivisionError: division by zero"}
    report = build_report(rec)
    assert report.script.outcome == "error" and report.script.name == "show.py"
    assert _codes(report)[0] == "script_error"
    assert "ZeroDivisionError" in report.warnings[0].message
    assert "script: show.py stopped with an error: ZeroDivisionError" in "\n".join(
        report.summary_lines())
    old = crossing_show()
    old.meta.update(script="old.py", script_outcome="ValueError: bad")
    assert build_report(old).script.model_dump() == {"name": "old.py", "outcome": "error",
                                                     "message": "ValueError: bad"}
    old.meta["script_outcome"] = "ok"
    assert build_report(old).script.outcome == "ok"
    assert "script_error" not in _codes(build_report(old))


def test_every_warning_code_comes_from_the_recording():
    rec = crossing_show()
    rec.meta["script"] = {"name": "s.py", "outcome": "time_limit", "message": None}
    rec.events += [Event(EventKind.LINK_LOSS, 3.0, (1,), {"silent_s": 2.5}),
                   Event(EventKind.FAILSAFE, 3.0, (1,)),
                   Event(EventKind.GEOFENCE_BREACH, 4.0, (0,)),
                   Event(EventKind.TIME_LIMIT, 10.0, (), {"time_limit_s": 10.0}),
                   Event(EventKind.AUTO_LAND, 9.0, (0, 1))]
    rec.vel[50:, 0, 0] += 1.5  # drone 0's velocity jumps by 1.5 m/s in 0.1 s: 15 m/s^2
    report = build_report(rec)
    assert _codes(report) == ["time_limit", "collision", "crashed", "not_landed",
                              "auto_landed", "failsafe", "link_lost", "commands_failed",
                              "geofence", "limits_exceeded"]
    by_code = {w.code: w for w in report.warnings}
    assert by_code["not_landed"].drones == [0, 1] and "land()" in by_code["not_landed"].message
    assert by_code["link_lost"].drones == [1] and "2.5 s" in by_code["link_lost"].message
    assert by_code["auto_landed"].drones == [0, 1]
    assert by_code["time_limit"].message.startswith("the show reached its time limit of 10 s")
    assert by_code["limits_exceeded"].drones == [0]
    assert by_code["limits_exceeded"].message == (
        "acceleration (over one sample interval) reached 15 m/s^2, 3.75x the limit of "
        "4 m/s^2 (at most 2.5x passes; drone 0)")
    text = "\n".join(report.summary_lines())
    assert "10 warnings:" in text and "  geofence: drone 0 left the geofence" in text


def test_a_saved_recording_scores_the_same_report(tmp_path):
    rec = crossing_show()
    rec.meta["script"] = {"name": "s.py", "outcome": "ok", "message": None}
    rec.events.append(Event(EventKind.FAILSAFE, 3.0, (1,)))
    loaded = type(rec).load(rec.save(tmp_path / "r.npz"))
    assert build_report(loaded) == build_report(rec)


def test_forgetting_land_is_a_warning_of_a_real_flight():
    from client_api import Show
    from client_api.show import use_show

    show = Show.local(2, fidelity="kinematic")
    use_show(show)
    try:
        show.connect(0).takeoff(2.0)
        recording = show.finish()
    finally:
        use_show(None)
    recording.meta["script"] = {"name": "hover.py", "outcome": "ok", "message": None}
    report = build_report(recording)
    assert _codes(report) == ["not_landed"] and report.warnings[0].drones == [0]
    assert "not_landed: drone 0 still in the air" in "\n".join(report.summary_lines())


def test_report_of_a_single_drone_has_no_pairs_and_passes():
    t = np.arange(5) / 5.0
    report = build_report(recording_from(t, np.zeros((5, 1, 3)),
                                         state=np.full((5, 1), DroneState.LANDED)))
    assert report.min_separation_m is None and report.min_separation_pair is None
    assert report.p_coll_ok and report.hotspots == [] and report.link is None
    assert report.timeline.min_separation_m == [None] * 5
    assert "closest approach: none" in "\n".join(report.summary_lines())
    assert report.warnings == [] and "warnings: none" in report.summary_lines()


def test_docs_report_schema_is_up_to_date():
    assert (ROOT / "docs" / "report-schema.md").read_text() == schema_markdown(), (
        "regenerate: python -m planner.report > docs/report-schema.md")
