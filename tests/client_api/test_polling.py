"""Telemetry reads cost show time as on a real link, so polling loops end where a real one would."""

from __future__ import annotations

import pytest

from client_api import Show, ShowTimeLimitError


def test_the_polling_loop_of_the_issue_ends_with_the_drone_where_a_real_one_would_be():
    show = Show.local(n_drones=1, seed=2, fidelity="dynamic")
    d = show.connect(0)
    d.takeoff(2.0)
    d.goto(5, 0, 2, wait=False)
    reads = 0
    while d.get_position()[0] < 4.5:
        reads += 1
        assert reads < 10_000, "the loop makes no progress in show time"
    engine = show.transport.engine
    x_now = engine.fleet.pos[0, 0]
    # It ended as soon as a report past 4.5 m arrived: the drone had just crossed it, at most
    # a frame plus the latency (and a physics step) before, at no more than 2 m/s.
    lag_s = engine.link.frame_s + engine.link.latency_s + 2 * engine.dt_s
    assert 4.5 <= x_now < 4.5 + 2.0 * lag_s
    assert d.get_telemetry().age_s <= lag_s
    assert show.time_s < 5.0  # 5 m at 2 m/s after a ~1 s takeoff, not the time limit


def test_a_read_returns_a_new_report_or_waits_for_one():
    show = Show.local(n_drones=16, seed=0, fidelity="dynamic")
    d = show.connect(3)
    show.sleep(0.1)
    first = d.get_telemetry()
    assert show.time_s == pytest.approx(0.1)  # a report arrived since the start: no wait
    second = d.get_telemetry()
    frame_s = show.transport.engine.link.frame_s
    assert second.sampled_at_s == pytest.approx(first.sampled_at_s + frame_s)
    assert show.time_s - 0.1 <= frame_s + 0.005 + 1e-9


def test_reading_every_drone_of_a_1000_drone_show_costs_about_one_frame():
    show = Show.local(n_drones=1000, seed=0, fidelity="kinematic")
    drones = [show.connect(i) for i in range(1000)]
    frame_s = show.transport.engine.link.frame_s  # 1.001 s
    step_s = show.transport.engine.dt_s
    for _ in range(3):
        t0 = show.time_s
        positions = [d.get_position() for d in drones]
        assert len(positions) == 1000
        assert show.time_s - t0 <= frame_s + 0.002 + step_s + 1e-9
    t0 = show.time_s
    for d in reversed(drones):  # the last drone's report comes last in a frame: one wait
        d.get_position()
    assert show.time_s - t0 <= frame_s + 0.002 + step_s + 1e-9


def test_polling_a_handle_makes_progress():
    show = Show.local(n_drones=1, fidelity="kinematic")
    handle = show.connect(0).takeoff(2.0, wait=False)
    polls = 0
    while not handle.done():
        polls += 1
        assert polls < 10_000
    assert show.connect(0).get_position()[2] == pytest.approx(2.0, abs=0.05)


def test_a_polling_loop_that_never_ends_is_cut_off_at_the_time_limit():
    show = Show.local(n_drones=1, fidelity="kinematic", time_limit_s=3.0)
    d = show.connect(0)
    with pytest.raises(ShowTimeLimitError):
        while d.get_position()[2] < 1.0:  # never took off
            pass
    assert show.time_s == pytest.approx(3.0)


def test_a_polling_script_flies_the_same_show_every_time():
    def fly() -> tuple:
        show = Show.local(n_drones=3, seed=4, fidelity="dynamic", link={"loss_prob": 0.2})
        d = show.connect(1)
        d.takeoff(2.0)
        d.goto(4, 0, 2, wait=False)
        while d.get_position()[0] < 3.0:
            pass
        rec = show.finish()
        return show.time_s, rec.pos.tobytes()

    assert fly() == fly()


def test_polling_a_handle_leaves_the_scripts_unread_telemetry_unread():
    show = Show.local(n_drones=1, fidelity="kinematic")
    d = show.connect(0)
    handle = d.takeoff(2.0, wait=False)
    before = d.get_telemetry()
    assert not handle.done()  # one round trip: the drone's next report arrives
    t_s = show.time_s
    assert t_s > before.sampled_at_s
    unread = d.get_telemetry()  # the poll did not take that report: it is read at once
    assert show.time_s == t_s
    assert unread.sampled_at_s > before.sampled_at_s
