"""Show files: formation and recording JSON, the Skybrush CSV ZIP round trip, plans exported
by sampling, content detection, and ``showlab export``."""

from __future__ import annotations

import json
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest

from planner import io
from planner.formations import star
from planner.limits import DroneLimits
from planner.recording import DroneState, Recording
from planner.trajectories.plan import from_moves
from server.cli import main

ROOT = Path(__file__).resolve().parents[2]


def make_recording(n=4, t_count=50, seed=0) -> Recording:
    rng = np.random.default_rng(seed)
    t = np.arange(t_count) / 25.0
    pos = rng.uniform(-20, 20, (t_count, n, 3)) + [0, 0, 30]
    led = rng.integers(0, 256, (t_count, n, 3))
    return Recording(t=t, pos=pos, vel=np.zeros_like(pos), led=led,
                     state=np.full((t_count, n), DroneState.FLYING), meta={"seed": seed})


@pytest.fixture
def plan():
    a = np.array([[0.0, 0, 10], [5, 0, 10], [10, 0, 10]])
    return from_moves(np.stack([a, a + [0, 0, 8]], axis=1), DroneLimits())


def test_formation_json_round_trip_and_minimal_files(tmp_path):
    f = star(20, 1.5, center_m=(0, 0, 30), color=(10, 20, 30))
    path = io.save_formation(f, tmp_path / "star.json")
    back = io.load_formation(path)
    assert back.name == f.name and np.array_equal(back.points, f.points)
    assert np.array_equal(back.colors, f.colors)
    (tmp_path / "min.json").write_text(json.dumps({"points": [[0, 0, 1]], "colors": [[1, 2, 3]]}))
    assert len(io.load_formation(tmp_path / "min.json")) == 1
    (tmp_path / "bad.json").write_text(json.dumps({"points": [[0, 0, 1]]}))
    with pytest.raises(ValueError, match="bad.json.*colors"):
        io.load_formation(tmp_path / "bad.json")


def test_skybrush_csv_round_trip_keeps_positions_to_the_mm_and_colours_exactly(tmp_path):
    rec = make_recording()
    path = io.export_skybrush_csv(rec, tmp_path / "show.zip")
    with zipfile.ZipFile(path) as zf:
        names = zf.namelist()
        first = zf.read(names[0]).decode().splitlines()
    assert names == [f"drone_{i:04d}.csv" for i in range(1, 5)]
    assert first[0] == "Time [msec],x [m],y [m],z [m],Red,Green,Blue"
    assert first[2].split(",")[0] == "40"  # integer milliseconds at 25 Hz
    back = io.import_skybrush_csv(path)
    assert back.n_drones == 4 and np.allclose(back.t, rec.t)
    assert np.max(np.abs(back.pos - rec.pos)) <= 0.0005 + 1e-6
    assert np.array_equal(back.led, rec.led)
    assert back.meta["drone_names"] == [n[:-4] for n in names]


def test_skybrush_import_merges_different_times_per_drone(tmp_path):
    header = "Time [msec],x [m],y [m],z [m],Red,Green,Blue\n"
    with zipfile.ZipFile(tmp_path / "x.zip", "w") as zf:
        zf.writestr("Drone 10.csv", header + "0,0,0,0,1,1,1\n1000,10,0,0,2,2,2\n")
        zf.writestr("Drone 2.csv", header + "0,5,5,5,9,9,9\n500,5,5,6,8,8,8\n1000,5,5,7,7,7,7\n")
    rec = io.import_skybrush_csv(tmp_path / "x.zip")
    assert rec.meta["drone_names"] == ["Drone 2", "Drone 10"]  # natural order
    assert rec.t.tolist() == [0.0, 0.5, 1.0]
    assert rec.pos[1, 1].tolist() == [5.0, 0.0, 0.0]  # interpolated halfway
    assert rec.led[1, 1].tolist() == [1, 1, 1]  # colour held from the last keyframe
    assert rec.state[0, 1] == DroneState.LANDED and rec.state[0, 0] == DroneState.FLYING


def test_skybrush_import_rejects_wrong_headers(tmp_path):
    with zipfile.ZipFile(tmp_path / "bad.zip", "w") as zf:
        zf.writestr("a.csv", "time,x,y,z\n0,0,0,0\n")
    with pytest.raises(ValueError, match="header must be"):
        io.import_skybrush_csv(tmp_path / "bad.zip")


def test_failed_export_leaves_no_file(tmp_path):
    rec = make_recording()
    rec.t = np.arange(rec.n_samples) * 1e-4  # 0.1 ms apart: collide at 1 ms resolution
    with pytest.raises(ValueError, match="1 ms"):
        io.export_skybrush_csv(rec, tmp_path / "x.zip")
    assert list(tmp_path.iterdir()) == []


def test_a_plan_exports_by_being_sampled(tmp_path, plan):
    io.export_show(plan, tmp_path / "plan.zip", "skybrush-csv")
    back = io.import_skybrush_csv(tmp_path / "plan.zip")
    sampled = plan.to_recording()
    assert back.n_drones == 3 and np.allclose(back.pos, sampled.pos, atol=6e-4)
    io.export_show(plan, tmp_path / "plan_rec.json", "json")
    assert io.load_recording_json(tmp_path / "plan_rec.json").n_samples == sampled.n_samples
    with pytest.raises(TypeError, match="to_recording"):
        io.as_recording(object())


def test_load_show_tells_files_apart_by_content(tmp_path, plan):
    rec = make_recording()
    rec.save(tmp_path / "a.bin")  # an .npz under another name
    io.save_recording_json(rec, tmp_path / "b.data")
    plan.save(tmp_path / "c.json")
    io.export_skybrush_csv(rec, tmp_path / "d.zip")
    assert np.array_equal(io.load_show(tmp_path / "a.bin").pos, rec.pos)
    assert np.array_equal(io.load_show(tmp_path / "b.data").led, rec.led)
    assert io.load_show(tmp_path / "c.json").n_drones == 3
    assert io.load_show(tmp_path / "d.zip").n_drones == 4
    (tmp_path / "e.json").write_text("{\"hello\": 1}")
    for name in ("e.json", "missing.npz"):
        with pytest.raises(ValueError, match=name):
            io.load_show(tmp_path / name)


def test_cli_export_recording_and_plan(tmp_path, plan, capsys):
    make_recording().save(tmp_path / "rec.npz")
    plan.save(tmp_path / "plan.json")
    assert main(["export", str(tmp_path / "rec.npz"), "--format", "skybrush-csv",
                 "--out", str(tmp_path / "rec.zip")]) == 0
    assert io.import_skybrush_csv(tmp_path / "rec.zip").n_drones == 4
    assert main(["export", str(tmp_path / "plan.json"), "--format", "json",
                 "--out", str(tmp_path / "plan_rec.json")]) == 0
    assert io.load_recording_json(tmp_path / "plan_rec.json").n_drones == 3
    assert "3 drones" in capsys.readouterr().out
    (tmp_path / "junk.json").write_text("[1, 2]")
    assert main(["export", str(tmp_path / "junk.json"), "--format", "json",
                 "--out", str(tmp_path / "out.json")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("showlab export: ") and "\n" not in err
    assert not (tmp_path / "out.json").exists()


def test_cli_export_as_a_subprocess(tmp_path):
    make_recording(n=2).save(tmp_path / "rec.npz")
    done = subprocess.run([sys.executable, "-m", "server.cli", "export", str(tmp_path / "rec.npz"),
                           "--format", "skybrush-csv", "--out", str(tmp_path / "x.zip")],
                          cwd=ROOT, capture_output=True, text=True, timeout=60)
    assert done.returncode == 0, done.stderr
    assert zipfile.ZipFile(tmp_path / "x.zip").namelist() == ["drone_0001.csv", "drone_0002.csv"]
