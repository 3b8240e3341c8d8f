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


def test_report_of_a_single_drone_has_no_pairs_and_passes():
    t = np.arange(5) / 5.0
    report = build_report(recording_from(t, np.zeros((5, 1, 3))))
    assert report.min_separation_m is None and report.min_separation_pair is None
    assert report.p_coll_ok and report.hotspots == [] and report.link is None
    assert report.timeline.min_separation_m == [None] * 5
    assert "closest approach: none" in "\n".join(report.summary_lines())


def test_docs_report_schema_is_up_to_date():
    assert (ROOT / "docs" / "report-schema.md").read_text() == schema_markdown(), (
        "regenerate: python -m planner.report > docs/report-schema.md")
