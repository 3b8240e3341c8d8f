"""The student API on the embedded simulator: blocking semantics, handles, parallel, telemetry."""

from __future__ import annotations

import math
import subprocess
import sys

import numpy as np
import pytest

from client_api import (
    CommandTimeoutError,
    DroneIdError,
    Show,
    ShowTimeLimitError,
    TransportError,
)
from client_api.protocol import Phase


@pytest.fixture
def show() -> Show:
    return Show.local(n_drones=4, seed=1, fidelity="kinematic")


def test_importing_client_api_does_not_load_the_simulator():
    code = "import sys, client_api; print(any(m.startswith('server') for m in sys.modules))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


def test_connect_outside_the_show_names_the_valid_range(show):
    with pytest.raises(DroneIdError, match="valid ids are 0 to 3"):
        show.connect(4)
    with pytest.raises(DroneIdError):
        show.connect(-1)
    assert show.connect(2) is show.connect(2)


def test_takeoff_blocks_until_the_drone_hovers_at_altitude(show):
    d = show.connect(0)
    t0 = show.time_s
    d.takeoff(3.0)
    assert show.time_s - t0 > 1.0  # 3 m at <= 3 m/s up takes more than a second
    x, y, z = d.get_position()
    assert z == pytest.approx(3.0, abs=0.1)
    assert (x, y) == pytest.approx(tuple(show.home_positions[0][:2]), abs=0.05)


def test_goto_takes_about_distance_over_speed(show):
    d = show.connect(0)
    d.takeoff(2.0)
    x, y, _ = d.get_position()
    t0 = show.time_s
    d.goto(x + 10.0, y, 2.0, speed=2.0)
    elapsed = show.time_s - t0
    # 10 m at 2 m/s with 4 m/s^2 ramps: 5.5 s of flight, plus link latency to deliver and report
    assert 5.4 < elapsed < 6.5
    assert d.get_position()[0] == pytest.approx(x + 10.0, abs=0.1)


def test_wait_false_returns_a_handle_at_once(show):
    d = show.connect(1)
    t0 = show.time_s
    handle = d.takeoff(2.0, wait=False)
    assert show.time_s == t0
    assert not handle.done()
    handle.wait()
    assert handle.done() and handle.status.phase is Phase.DONE
    assert show.time_s > t0


def test_handle_wait_with_timeout_raises_when_time_runs_out(show):
    d = show.connect(0)
    d.takeoff(2.0)
    handle = d.goto(40.0, 0.0, 2.0, speed=1.0, wait=False)
    with pytest.raises(CommandTimeoutError, match="not finished after 1 s"):
        handle.wait(timeout=1.0)
    handle.wait()


def test_parallel_flies_drones_together(show):
    drones = [show.connect(i) for i in range(4)]
    t0 = show.time_s
    with show.parallel():
        for d in drones:
            d.takeoff(3.0)
    together = show.time_s - t0
    for d in drones:
        assert d.get_position()[2] == pytest.approx(3.0, abs=0.1)
    solo = Show.local(n_drones=1, seed=1, fidelity="kinematic")
    t1 = solo.time_s
    solo.connect(0).takeoff(3.0)
    # four takeoffs in parallel take about as long as one, not four times as long
    assert together < 1.5 * (solo.time_s - t1)


def test_commands_of_one_drone_run_in_order_and_wait_collects_them(show):
    d = show.connect(0)
    d.takeoff(2.0, wait=False)
    x, y, _ = show.home_positions[0]
    d.goto(x + 3, y, 2.0, speed=2.0, wait=False)
    d.goto(x + 3, y + 3, 2.0, speed=2.0, wait=False)
    show.wait(d)
    assert d.get_position()[:2] == pytest.approx((x + 3, y + 3), abs=0.1)


def test_sleep_advances_show_time_and_rejects_negative(show):
    t0 = show.time_s
    show.sleep(2.5)
    assert show.time_s == pytest.approx(t0 + 2.5, abs=0.05)
    with pytest.raises(ValueError):
        show.sleep(-1)


def test_telemetry_is_as_stale_as_the_link(show):
    d = show.connect(0)
    d.takeoff(2.0)
    t = d.get_telemetry()
    assert t.age_s >= 0
    assert t.state == "flying"
    assert 0 < t.battery_pct <= 100
    big = Show.local(n_drones=400, seed=1, fidelity="kinematic")
    big.sleep(3.0)
    ages = [big.connect(i).get_telemetry().age_s for i in range(0, 400, 40)]
    # a 400-slot frame is long: reports are older on average than a 4-drone show's
    small_ages = [show.connect(i).get_telemetry().age_s for i in range(4)]
    assert np.mean(ages) > 5 * np.mean(small_ages)


def test_a_script_that_never_stops_is_cut_off_at_the_time_limit():
    show = Show.local(n_drones=1, seed=1, fidelity="kinematic", time_limit_s=20.0)
    with pytest.raises(ShowTimeLimitError, match="time limit of 20 s"):
        while True:
            show.sleep(1.0)
    assert show.time_s == pytest.approx(20.0, abs=1.0)


def test_after_the_script_the_show_runs_until_idle(show):
    d = show.connect(0)
    d.takeoff(2.0)
    d.goto(10.0, 0.0, 2.0, speed=2.0, wait=False)  # the script ends without waiting or landing
    recording = show.finish()
    final = recording.pos[-1, 0]
    assert final[0] == pytest.approx(10.0, abs=0.2) and final[2] == pytest.approx(2.0, abs=0.2)
    assert recording.duration_s < 60


def test_from_env_reads_the_drone_count_and_refuses_an_unknown_server():
    show = Show.from_env({"SHOWLAB_DRONES": "3", "SHOWLAB_FIDELITY": "kinematic"})
    assert show.n_drones == 3
    with pytest.raises(TransportError, match="SHOWLAB_SERVER"):
        Show.from_env({"SHOWLAB_SERVER": "https://course.example"})


def test_goto_distance_matches_the_flown_path_in_dynamic_fidelity():
    show = Show.local(n_drones=1, seed=3, fidelity="dynamic")
    d = show.connect(0)
    d.takeoff(2.0)
    d.goto(4.0, 3.0, 2.0, speed=2.0)
    x, y, z = d.get_position()
    assert math.dist((x, y, z), (4.0, 3.0, 2.0)) < 0.2
