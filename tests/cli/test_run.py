"""``showlab run`` on every example and on broken student scripts, as a real subprocess."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from planner.recording import Recording

ROOT = Path(__file__).resolve().parents[2]
EXAMPLES = ROOT / "examples"


def showlab(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "server.cli", *args], cwd=cwd,
                          capture_output=True, text=True, timeout=600)


@pytest.mark.parametrize(("example", "options", "drones"), [
    ("lit_square.py", [], 1),
    ("grid_to_ring.py", ["--drones", "16"], 16),
    ("collide.py", ["--drones", "2"], 2),
    ("lossy_link.py", ["--drones", "4", "--loss", "0.3", "--seed", "5"], 4),
])
def test_each_example_writes_its_recording_report_and_summary(tmp_path, example, options, drones):
    out = tmp_path / "out"
    result = showlab("run", str(EXAMPLES / example), *options, "--out", str(out), cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    recording = Recording.load(out / "recording.npz")
    report = json.loads((out / "report.json").read_text())
    assert recording.n_drones == drones == report["drones"]
    assert report["duration_s"] == pytest.approx(recording.duration_s, abs=0.1)
    for word in ("drones", "collisions", "closest approach"):
        assert word in result.stdout.lower()
    if example == "collide.py":
        assert report["collisions"] >= 1 and sorted(report["crashed"]) == [0, 1]
    else:
        assert report["collisions"] == 0
    if example == "lossy_link.py":
        assert report["link"]["lost"] > 0


def test_a_student_exception_points_at_the_students_line(tmp_path):
    script = tmp_path / "mistake.py"
    script.write_text("from client_api import connect\n\nd = connect(0)\nd.goto(1, 1, 1)\n")
    result = showlab("run", str(script), "--out", str(tmp_path / "o"), cwd=tmp_path)
    assert result.returncode == 1
    assert 'mistake.py", line 4' in result.stderr
    assert "NotFlyingError" in result.stderr
    assert "client_api/" not in result.stderr and "server/" not in result.stderr  # no internals
    assert (tmp_path / "o" / "report.json").exists()  # the show is still scored


def test_a_syntax_error_is_the_students(tmp_path):
    script = tmp_path / "broken.py"
    script.write_text("from client_api import connect\nd = connect(0\n")
    result = showlab("run", str(script), "--out", str(tmp_path / "o"), cwd=tmp_path)
    assert result.returncode == 1
    assert "SyntaxError" in result.stderr and "broken.py" in result.stderr
    assert "server/" not in result.stderr


def test_a_missing_import_is_the_students(tmp_path):
    script = tmp_path / "needs.py"
    script.write_text("import no_such_module_here\n")
    result = showlab("run", str(script), "--out", str(tmp_path / "o"), cwd=tmp_path)
    assert result.returncode == 1
    assert "ModuleNotFoundError" in result.stderr and 'needs.py", line 1' in result.stderr


def test_the_scripts_folder_is_importable_like_python_does(tmp_path):
    (tmp_path / "helpers.py").write_text("ALTITUDE = 2.5\n")
    script = tmp_path / "main.py"
    script.write_text("from client_api import connect\nfrom helpers import ALTITUDE\n"
                      "connect(0).takeoff(ALTITUDE)\n")
    result = showlab("run", str(script), "--fidelity", "kinematic", "--out", str(tmp_path / "o"),
                     cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    assert Recording.load(tmp_path / "o" / "recording.npz").pos[-1, 0, 2] == pytest.approx(2.5,
                                                                                          abs=0.1)


def test_bad_options_are_usage_errors(tmp_path):
    assert showlab("run", str(tmp_path / "missing.py"), cwd=tmp_path).returncode == 2
    script = tmp_path / "ok.py"
    script.write_text("pass\n")
    result = showlab("run", str(script), "--loss", "1.5", cwd=tmp_path)
    assert result.returncode == 2 and "loss" in result.stderr
    assert not (tmp_path / "runs").exists()


def test_a_script_that_never_stops_is_cut_off_and_still_scored(tmp_path):
    script = tmp_path / "forever.py"
    script.write_text("from client_api import connect, sleep\n\nd = connect(0)\nd.takeoff(2.0)\n"
                      "while True:\n    sleep(1.0)\n")
    result = showlab("run", str(script), "--fidelity", "kinematic", "--time-limit", "15",
                     "--out", str(tmp_path / "o"), cwd=tmp_path)
    assert result.returncode == 1
    assert "ShowTimeLimitError" in result.stderr and "time limit of 15 s" in result.stderr
    assert 'forever.py", line 6' in result.stderr
    report = json.loads((tmp_path / "o" / "report.json").read_text())
    assert report["duration_s"] == pytest.approx(15.0, abs=0.5)


def test_a_script_that_forgets_to_land_is_still_scored_hovering(tmp_path):
    script = tmp_path / "hover.py"
    script.write_text("from client_api import connect\n\nd = connect(0)\nd.takeoff(4.0)\n")
    result = showlab("run", str(script), "--fidelity", "kinematic", "--out", str(tmp_path / "o"),
                     cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    recording = Recording.load(tmp_path / "o" / "recording.npz")
    assert recording.pos[-1, 0, 2] == pytest.approx(4.0, abs=0.05)
    assert recording.duration_s < 30  # idle (hovering) ends the show, not the time limit


def test_a_correct_flight_is_reported_within_the_drone_limits(tmp_path):
    out = tmp_path / "out"
    result = showlab("run", str(EXAMPLES / "lit_square.py"), "--out", str(out), cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    report = json.loads((out / "report.json").read_text())
    assert report["speed_within_limits"] and report["accel_within_limits"]
