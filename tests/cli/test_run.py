"""``showlab run`` on every example and on broken student scripts, as a real subprocess.

Tests that check different things about the same command share its one run (module-scoped
fixtures ``run_example`` and ``spinning``); each still runs it when selected alone."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path

import pytest

from planner.recording import DroneState, EventKind, Recording

ROOT = Path(__file__).resolve().parents[2]
EXAMPLES = ROOT / "examples"


def python_env() -> dict[str, str]:
    """The environment of a subprocess that runs this tree's code (not an installed copy)."""
    return {**os.environ, "PYTHONPATH": os.pathsep.join(
        p for p in (str(ROOT), os.environ.get("PYTHONPATH")) if p)}


def showlab(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "server.cli", *args], cwd=cwd,
                          capture_output=True, text=True, timeout=600, env=python_env())


#: A finished ``showlab run``: the process and its ``--out`` folder.
Ran = tuple[subprocess.CompletedProcess, Path]


@pytest.fixture(scope="module")
def run_example(tmp_path_factory) -> Callable[..., Ran]:
    """``run_example(name, *options)``: ``showlab run examples/name *options`` into a fresh
    folder, run once per module for the same arguments."""
    runs: dict[tuple[str, ...], Ran] = {}

    def run(example: str, *options: str) -> Ran:
        if (example, *options) not in runs:
            here = tmp_path_factory.mktemp("example")
            result = showlab("run", str(EXAMPLES / example), *options, "--out",
                             str(here / "out"), cwd=here)
            runs[example, *options] = result, here / "out"
        return runs[example, *options]
    return run


@pytest.mark.parametrize(("example", "options", "drones"), [
    ("lit_square.py", [], 1),
    ("grid_to_ring.py", ["--drones", "16"], 16),
    ("collide.py", ["--drones", "2"], 2),
    ("lossy_link.py", ["--drones", "4", "--loss", "0.3", "--seed", "5"], 4),
])
def test_each_example_writes_its_recording_report_and_summary(run_example, example, options,
                                                              drones):
    result, out = run_example(example, *options)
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
    recording = Recording.load(tmp_path / "o" / "recording.npz")
    assert recording.meta["script"]["outcome"] == "time_limit"
    # the show landed the drone after the limit: 1 s hold, 2 m down at 2 m/s
    assert 15.0 + 2.0 < recording.duration_s < 15.0 + 5.0
    assert recording.pos[-1, 0, 2] == pytest.approx(0.0, abs=0.05)


def test_a_script_that_forgets_to_land_is_still_scored_hovering(tmp_path):
    script = tmp_path / "hover.py"
    script.write_text("from client_api import connect\n\nd = connect(0)\nd.takeoff(4.0)\n")
    result = showlab("run", str(script), "--fidelity", "kinematic", "--out", str(tmp_path / "o"),
                     cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    recording = Recording.load(tmp_path / "o" / "recording.npz")
    assert recording.pos[-1, 0, 2] == pytest.approx(4.0, abs=0.05)
    assert recording.duration_s < 30  # idle (hovering) ends the show, not the time limit
    assert recording.meta["script"] == {"name": "hover.py", "outcome": "ok", "message": None}
    assert EventKind.AUTO_LAND not in {e.kind for e in recording.events}  # ok: not landed


def test_a_correct_flight_is_reported_within_the_drone_limits(run_example):
    result, out = run_example("lit_square.py")
    assert result.returncode == 0, result.stderr
    report = json.loads((out / "report.json").read_text())
    assert report["speed_within_limits"] and report["accel_within_limits"]


# ------------------------------------------------------- the script's end in the recording
def test_a_script_error_lands_the_other_drones_and_is_in_the_recordings_meta(tmp_path):
    script = tmp_path / "half.py"
    script.write_text("from client_api import connect, parallel\n\n"
                      "with parallel():\n    for i in range(3):\n        connect(i).takeoff(3.0)\n"
                      "connect(1).land()\nconnect(0).goto(0, 0, 200)\n")
    result = showlab("run", str(script), "--drones", "3", "--fidelity", "kinematic",
                     "--out", str(tmp_path / "o"), cwd=tmp_path)
    assert result.returncode == 1
    recording = Recording.load(tmp_path / "o" / "recording.npz")
    script_meta = recording.meta["script"]
    assert script_meta["name"] == "half.py" and script_meta["outcome"] == "error"
    assert script_meta["message"].startswith("GeofenceError: ")
    assert "script_outcome" not in recording.meta
    auto = [e for e in recording.events if e.kind == EventKind.AUTO_LAND]
    assert len(auto) == 1 and auto[0].drones == (0, 2) and auto[0].data["reason"] == "error"
    assert recording.state[-1].tolist() == [DroneState.LANDED] * 3


# --------------------------------------------------------------- wall clock and spinning
SPIN = "from client_api import connect\n\nd = connect(0)\nd.takeoff(2.0)\nwhile True:\n    pass\n"


@pytest.fixture(scope="module")
def spinning(tmp_path_factory) -> Ran:
    """One run of SPIN with a spin warning after 0.3 s and a wall limit of 2 s, shared by the
    wall-limit and spin-warning tests: the process and the script's folder."""
    here = tmp_path_factory.mktemp("spin")
    script = here / "spin.py"
    script.write_text(SPIN)
    result = showlab("run", str(script), "--fidelity", "kinematic", "--spin-warning", "0.3",
                     "--wall-limit", "2", "--out", str(here / "o"), cwd=here)
    return result, here


def test_the_wall_limit_stops_a_spinning_script_at_its_line_and_lands_the_drone(spinning):
    result, here = spinning
    assert result.returncode == 1
    assert "more than 2 s of wall-clock time" in result.stderr
    assert 'spin.py", line 5' in result.stderr or 'spin.py", line 6' in result.stderr
    recording = Recording.load(here / "o" / "recording.npz")
    assert recording.meta["script"]["outcome"] == "timeout"
    assert recording.state[-1, 0] == DroneState.LANDED


def test_a_script_spinning_without_calls_is_told_its_line_and_to_sleep(spinning):
    result, here = spinning
    script = here / "spin.py"
    warnings = [line for line in result.stderr.splitlines() if "without calling the show" in line]
    assert len(warnings) == 1  # once per spell, not every tick
    assert f"{script.resolve()}:5" in warnings[0] or f"{script.resolve()}:6" in warnings[0]
    assert "sleep(" in warnings[0]


def test_a_script_that_keeps_calling_the_show_gets_no_spin_message(tmp_path):
    script = tmp_path / "poll.py"
    script.write_text("from client_api import connect\n\nd = connect(0)\nd.takeoff(2.0)\n"
                      "d.goto(5, 0, 2, wait=False)\nwhile d.get_position()[0] < 4.5:\n    pass\n"
                      "d.land()\n")
    result = showlab("run", str(script), "--spin-warning", "0.2", "--out", str(tmp_path / "o"),
                     cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    assert "without calling the show" not in result.stderr


# ------------------------------------------------------------------------- tracebacks
def plain_python(script: Path) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, str(script)], cwd=script.parent, capture_output=True,
                          text=True, timeout=120, env=python_env())


@pytest.mark.parametrize(("source", "hint"), [
    ("from client_api import connect\nd = connect(0)\nd.gotoo(1, 1, 1)\n",
     "Did you mean: 'goto'?"),
    ("from client_api import connect\ndrone = connect(0)\ndron.takeoff()\n",
     "Did you mean: 'drone'?"),
    ("from client_api import connect\nprint(connect(0).get_telemetry().position)\n",
     "Did you mean: 'position_m'?"),
    ("import numpy as np\nnp.linspace(0, 1, num=-1)\n", "must be non-negative."),
])
def test_a_typo_gets_every_hint_plain_python_gives_and_no_dependency_frame(tmp_path, source,
                                                                           hint):
    script = tmp_path / "typo.py"
    script.write_text(source)
    plain = plain_python(script).stderr.rstrip("\n").splitlines()
    result = showlab("run", str(script), "--out", str(tmp_path / "o"), cwd=tmp_path)
    assert result.returncode == 1
    assert plain[-1].endswith(hint)
    assert plain[-1] in result.stderr.splitlines()  # the same message line, hint included
    assert f'File "{script.resolve()}", line' in result.stderr
    for internal in ("site-packages", "pydantic", "client_api/", "server/", "runpy"):
        assert internal not in result.stderr
    recording = Recording.load(tmp_path / "o" / "recording.npz")
    assert recording.meta["script"]["message"].endswith(hint)


def test_an_unknown_telemetry_attribute_lists_the_ones_there_are(tmp_path):
    script = tmp_path / "tel.py"
    script.write_text("from client_api import connect\nprint(connect(0).get_telemetry().pos)\n")
    result = showlab("run", str(script), "--out", str(tmp_path / "o"), cwd=tmp_path)
    assert "'Telemetry' object has no attribute 'pos'; it has drone, position_m, velocity_mps," \
        in result.stderr
