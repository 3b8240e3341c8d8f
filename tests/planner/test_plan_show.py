"""plan_show (whole shows) and the ``showlab plan`` command on real files."""

from __future__ import annotations

import json

import numpy as np
import pytest

from planner.recording import DroneState, Recording
from planner.trajectories import Plan, ShowSpec, ground_grid, plan_show
from server.cli import main


def _ring(n: int, radius: float, z: float) -> np.ndarray:
    a = np.linspace(0, 2 * np.pi, n, endpoint=False)
    return np.c_[radius * np.cos(a), radius * np.sin(a), np.full(n, z)]


def _write_formation(path, name, points, color):
    colors = np.broadcast_to(np.asarray(color), points.shape).tolist()
    path.write_text(json.dumps({"name": name, "points": points.tolist(), "colors": colors}))
    return path


@pytest.fixture
def show_files(tmp_path):
    _write_formation(tmp_path / "ring.json", "ring", _ring(9, 5.0, 10.0), (255, 0, 0))
    line = np.c_[np.linspace(-8, 8, 9), np.zeros(9), np.full(9, 12.0)]
    _write_formation(tmp_path / "line.json", "line", line, (0, 255, 0))
    spec = {"name": "demo", "steps": [
        {"formation": "ring.json", "hold_s": 3.0,
         "leds": [{"t_s": 1.0, "color": [0, 0, 255], "effect": "pulse"}]},
        {"formation": "line.json", "hold_s": 2.0}]}
    (tmp_path / "show.json").write_text(json.dumps(spec))
    return tmp_path


def test_plan_show_takes_off_visits_every_formation_and_lands(show_files):
    plan = plan_show(show_files / "show.json")
    n = 9
    np.testing.assert_allclose(plan.starts, ground_grid(n))
    assert np.all(plan.ends[:, 2] == 0.0)
    np.testing.assert_allclose(plan.targets, plan.ends)
    arrive_ring, arrive_line = plan.meta["formation_times_s"]
    pos, _, _ = plan.state_at(np.array([arrive_ring, arrive_ring + 3.0, arrive_line]))
    ring = _ring(9, 5.0, 10.0)
    for frame in pos[:2]:  # reached and held
        d = np.linalg.norm(frame[:, None] - ring[None], axis=2)
        assert d.min(axis=1).max() < 1e-6 and len(set(d.argmin(axis=1))) == n
    assert np.all(np.abs(pos[2, :, 1]) < 1e-6) and np.all(pos[2, :, 2] == pytest.approx(12.0))
    leds = plan.leds_at(np.array([0.0, arrive_ring + 0.5, arrive_ring + 2.0, arrive_line]))
    assert np.all(leds[0] == 255)  # white on the ground
    assert np.all(leds[1] == [255, 0, 0]) and np.all(leds[2] == [0, 0, 255])
    assert np.all(leds[3] == [0, 255, 0])
    assert "pulse" in plan.led_effects
    rec = plan.sample(25)
    assert np.all(rec.state[0] == DroneState.LANDED) and np.all(rec.state[-1] == DroneState.LANDED)
    assert (rec.state == DroneState.TAKING_OFF).any() and (rec.state == DroneState.LANDING).any()


@pytest.mark.parametrize("method", ["staged", "astar"])
def test_plan_show_with_other_methods_keeps_d_safe(show_files, method):
    from planner.collision import pairwise_closest_approach

    plan = plan_show(show_files / "show.json", method=method, d_safe_m=1.0)
    rec = plan.sample(25)
    assert pairwise_closest_approach(rec.t, rec.pos, 0.999).min_separation_m >= 0.999
    assert [note["method"] for note in plan.meta["transitions"][:2]] == [method, method]


def test_show_spec_errors_name_the_problem(tmp_path):
    (tmp_path / "bad.json").write_text(json.dumps({"steps": [{"hold_s": 1}]}))
    with pytest.raises(ValueError, match="steps.0.formation"):
        ShowSpec.load(tmp_path / "bad.json")
    (tmp_path / "empty.json").write_text(json.dumps({"steps": []}))
    with pytest.raises(ValueError, match="not a valid show file"):
        ShowSpec.load(tmp_path / "empty.json")
    with pytest.raises(ValueError, match="LED effect"):
        ShowSpec.model_validate({"steps": [{"formation": "x.json", "leds": [{"effect": "x"}]}]})


def test_showlab_plan_writes_the_four_outputs(show_files, capsys):
    out = show_files / "out"
    code = main(["plan", str(show_files / "ring.json"), str(show_files / "line.json"),
                 "--method", "capt", "--out", str(out)])
    assert code == 0
    assert sorted(p.name for p in out.iterdir()) == sorted(
        ["plan.json", "recording.npz", "report.json", "show.py"])
    plan = Plan.load(out / "plan.json")
    rec = Recording.load(out / "recording.npz")
    report = json.loads((out / "report.json").read_text())
    assert plan.n_drones == rec.n_drones == report["drones"] == 9
    np.testing.assert_allclose(rec.pos[-1], plan.targets, atol=1e-4)
    assert report["completed"] is True and report["not_completed"] == []
    # The START -> TARGET move is CAPT's, and the whole flight keeps what the scoring needs.
    assert plan.meta["transitions"][1]["method"] == "capt"
    assert report["min_separation_m"] >= 1.644 and report["p_coll_ok"]
    compile((out / "show.py").read_text(), "show.py", "exec")
    printed = capsys.readouterr().out
    assert "show.py" in printed


def test_showlab_plan_on_a_show_file(show_files):
    out = show_files / "show_out"
    assert main(["plan", str(show_files / "show.json"), "--out", str(out),
                 "--method", "genetic", "--generations", "3", "--population", "6"]) == 0
    plan = Plan.load(out / "plan.json")
    assert np.all(plan.starts[:, 2] == 0) and np.all(plan.ends[:, 2] == 0)
    assert (out / "show.py").read_text().count(".takeoff(") == 9


def test_showlab_plan_errors_are_one_line_and_write_nothing(show_files, capsys):
    out = show_files / "nothing"
    assert main(["plan", str(show_files / "missing.json"), str(show_files / "line.json"),
                 "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.strip().count("\n") == 0 and "missing.json" in err
    # astar cannot place two goals at the same point: no plan, nothing written
    close = np.array([[0.0, 0, 10], [0.0, 0, 10]] + [[4.0 * k, 9, 10] for k in range(7)])
    _write_formation(show_files / "close.json", "close", close, (1, 2, 3))
    assert main(["plan", str(show_files / "ring.json"), str(show_files / "close.json"),
                 "--method", "astar", "--out", str(out)]) == 1
    err = capsys.readouterr().err
    assert err.startswith("showlab plan: ") and err.strip().count("\n") == 0
    assert "Traceback" not in err
    assert not out.exists() or not any(out.iterdir())
