"""The script watch in process: the wall limit never fires inside a show call; spin messages."""

from __future__ import annotations

import io

import pytest

from client_api import Show
from planner.recording import DroneState
from server.runner.inprocess import fly_script
from server.runner.watch import ScriptWatch


def test_a_show_call_longer_than_the_wall_limit_ends_before_the_script_is_stopped(tmp_path):
    script = tmp_path / "slow.py"
    script.write_text("from client_api import sleep\n\nsleep(1.5)\nprint('never')\n")
    show = Show.local(n_drones=1, fidelity="kinematic", realtime_factor=1.0)
    flown = fly_script(script, show, wall_limit_s=0.5, spin_warning_s=None)
    assert flown.outcome.outcome == "timeout"
    assert 'slow.py", line 3' in flown.outcome.traceback_text  # at the call, once it returned
    assert "more than 0.5 s of wall-clock time" in flown.outcome.message
    # the engine was not interrupted mid-step: the sleep ran its full 1.5 s of show time
    assert 1.5 <= flown.recording.duration_s < 1.5 + 0.04 + 1e-9  # whole 40 ms steps
    assert flown.recording.meta["script"]["outcome"] == "timeout"


def test_a_drone_flying_when_the_wall_limit_stops_the_script_is_landed(tmp_path):
    script = tmp_path / "spin.py"
    script.write_text("from client_api import connect\n\nconnect(0).takeoff(2.0)\n"
                      "while True:\n    pass\n")
    flown = fly_script(script, Show.local(n_drones=1, fidelity="kinematic"), wall_limit_s=0.3,
                       spin_warning_s=None)
    assert flown.outcome.outcome == "timeout"
    assert 'spin.py", line 4' in flown.outcome.traceback_text \
        or 'spin.py", line 5' in flown.outcome.traceback_text
    assert [e.drones for e in flown.recording.events if e.kind == "auto_land"] == [(0,)]
    assert flown.recording.state[-1, 0] == DroneState.LANDED


def test_a_script_that_swallows_the_stop_is_stopped_again(tmp_path):
    script = tmp_path / "stubborn.py"
    script.write_text("try:\n    while True:\n        pass\nexcept BaseException:\n    pass\n"
                      "while True:\n    pass\n")
    flown = fly_script(script, Show.local(n_drones=1, fidelity="kinematic"),
                       wall_limit_s=0.3, spin_warning_s=None)
    assert flown.outcome.outcome == "timeout"


def test_the_spin_message_names_the_line_once_per_spell(tmp_path):
    script = tmp_path / "spin.py"
    script.write_text("import time\nfrom client_api import sleep\n\n"
                      "t = time.monotonic()\nwhile time.monotonic() - t < 0.6:\n    pass\n"
                      "sleep(0.1)\nt = time.monotonic()\nwhile time.monotonic() - t < 0.6:\n"
                      "    pass\n")
    err = io.StringIO()
    flown = fly_script(script, Show.local(n_drones=1, fidelity="kinematic"),
                       spin_warning_s=0.2, stderr=err)
    assert flown.outcome.ok
    lines = err.getvalue().splitlines()
    assert len(lines) == 2  # one per spell without a call
    assert all(f"{script.resolve()}:" in line and "sleep(" in line for line in lines)
    assert ":5 " in lines[0] or ":6 " in lines[0]
    assert ":9 " in lines[1] or ":10 " in lines[1]


def test_limits_must_be_positive():
    with pytest.raises(ValueError, match="wall limit"):
        ScriptWatch(lambda f: True, wall_limit_s=0)
