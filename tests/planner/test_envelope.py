"""Limit checks judge what the drones did: compliant flights pass at both fidelities, real
breaks are caught, whatever the sampling."""

from __future__ import annotations

import numpy as np
import pytest

from client_api import Show
from client_api.show import use_show
from planner.envelope import (
    EXACT,
    FLOWN,
    PEAK_ACCEL_ALLOWANCE,
    SUSTAINED_ACCEL_ALLOWANCE,
    allowances_for,
    envelope,
    window_samples,
)
from planner.limits import DroneLimits
from planner.recording import DroneState
from planner.report import build_report
from tests.planner.test_collision import recording_from

LIMITS = DroneLimits()


def _square_and_dash(show: Show) -> None:
    """Every limit used at once: a lit square at 2 m/s with 90-degree corners, a climb at
    the up limit, a dash at the horizontal limit, a descent at the down limit, a goto
    replaced in mid-flight, landings."""
    a, b, c = (show.connect(i) for i in range(3))
    with show.parallel():
        a.takeoff(3.0)
        b.takeoff(5.0)
        c.takeoff(8.0)
    for x, y in [(4, 0), (4, 4), (0, 4), (0, 0)]:
        with show.parallel():
            a.goto(x, y, 3.0, speed=2.0)
            b.goto(x + 10, y, 5.0 + x)
            c.goto(-2 * x - 10, -2 * y, 8.0, speed=8.0)
    with show.parallel():
        b.goto(30, 30, 16.0)
        c.goto(-40, 0, 2.0)
    a.goto(-5, 10, 3.0, speed=8.0, wait=False)
    show.sleep(1.0)
    a.goto(5, 10, 6.0)
    with show.parallel():
        a.land()
        b.land()
        c.land()


@pytest.mark.parametrize("fidelity", ["kinematic", "dynamic"])
def test_a_compliant_script_passes_every_check_at_both_fidelities(fidelity):
    show = Show.local(3, fidelity=fidelity)
    use_show(show)
    try:
        _square_and_dash(show)
        recording = show.finish()
    finally:
        use_show(None)
    env = envelope(recording, LIMITS)
    # the kinematic fidelity flies the trapezoid itself: it gets float32 rounding only
    assert allowances_for(recording) is (EXACT if fidelity == "kinematic" else FLOWN)
    assert all(check.ok for check in env.checks), [
        (check.name, check.peak, check.allowed) for check in env.checks]
    report = build_report(recording)
    assert report.speed_within_limits and report.accel_within_limits
    assert not [w for w in report.warnings if w.code == "limits_exceeded"]
    # the drones did fly at their limits: the checks are not passing because nothing moved
    assert env.horizontal.peak > 0.95 * LIMITS.max_speed_horizontal_mps
    assert env.climb.peak > 0.95 * LIMITS.max_speed_up_mps
    assert env.sustained_accel.peak > 0.9 * LIMITS.max_accel_mps2


def _straight_run(vel_x: np.ndarray, rate: float = 25.0):
    t = np.arange(vel_x.size) / rate
    vel = np.zeros((t.size, 1, 3))
    vel[:, 0, 0] = vel_x
    pos = np.zeros_like(vel)
    pos[1:, 0, 0] = np.cumsum(0.5 * (vel_x[1:] + vel_x[:-1]) / rate)
    return recording_from(t, pos + [0, 0, 10], vel=vel)


def test_a_velocity_jump_is_caught_by_the_peak_check():
    # Cruising at 2 m/s, then 3 m/s from one sample to the next: 25 m/s^2 over 1/25 s,
    # though only about 2 m/s^2 on average over half a second.
    v = np.where(np.arange(100) < 50, 2.0, 3.0)
    env = envelope(_straight_run(v), LIMITS)
    assert env.peak_accel.peak == pytest.approx(25.0, rel=1e-5)
    assert not env.peak_accel.ok and env.peak_accel.offenders == [0]
    assert env.sustained_accel.ok and not env.accel_ok


def test_a_sustained_acceleration_over_the_limit_is_caught_at_any_sample_rate():
    for rate in (5.0, 25.0, 100.0):
        t = np.arange(0, 3.0, 1 / rate)
        accel = LIMITS.max_accel_mps2 * SUSTAINED_ACCEL_ALLOWANCE * 1.1
        env = envelope(_straight_run(accel * t, rate), LIMITS)
        assert env.sustained_accel.peak == pytest.approx(accel, rel=1e-4)
        assert not env.sustained_accel.ok and env.peak_accel.ok, rate


def test_a_trapezoid_at_the_limit_passes_exactly_at_coarse_sampling():
    # 4 m/s^2 up to 8 m/s and straight back down, sampled at 5 Hz across the corners.
    t = np.arange(0, 4.0 + 1e-9, 0.2)
    v = LIMITS.max_accel_mps2 * np.minimum(t, 4.0 - t)
    env = envelope(_straight_run(v, 5.0), LIMITS)
    assert env.sustained_accel.peak <= LIMITS.max_accel_mps2 * (1 + 1e-6)
    assert env.peak_accel.peak <= LIMITS.max_accel_mps2 * (1 + 1e-6)


def test_a_kinematic_recording_is_held_to_the_limits_themselves():
    """1 % over the speed limit, or 1 % over the acceleration limit throughout: within a flown
    rigid body's tracking allowances, caught in a kinematic recording (which flies the
    limited trapezoid exactly)."""
    t = np.arange(0, 4.0, 0.04)
    fast = _straight_run(np.minimum(1.01 * LIMITS.max_accel_mps2 * t, 1.01 * 8.0))
    assert allowances_for(fast) is FLOWN and envelope(fast, LIMITS).speed_ok
    assert envelope(fast, LIMITS).accel_ok
    fast.meta["fidelity"] = "kinematic"
    env = envelope(fast, LIMITS)
    assert allowances_for(fast) is EXACT
    assert not env.horizontal.ok and env.horizontal.allowed == pytest.approx(8.0 * 1.001)
    assert not env.sustained_accel.ok and not env.peak_accel.ok
    exact = _straight_run(np.minimum(LIMITS.max_accel_mps2 * t, 8.0))
    exact.meta["fidelity"] = "kinematic"
    assert envelope(exact, LIMITS).speed_ok and envelope(exact, LIMITS).accel_ok


def test_touchdown_and_wrecks_are_not_manoeuvres():
    v = np.where(np.arange(60) < 30, -2.0, 0.0)  # stops dead on the ground
    rec = _straight_run(v)
    rec.state[30:] = DroneState.LANDED
    assert envelope(rec, LIMITS).accel_ok
    rec.state[30:] = DroneState.CRASHED
    assert envelope(rec, LIMITS).accel_ok


def test_window_spans_half_a_second_of_samples():
    assert window_samples(np.arange(100) / 20.0) == 10
    assert window_samples(np.arange(3) / 1.0) == 1
    assert window_samples(np.array([0.0])) == 0
    assert PEAK_ACCEL_ALLOWANCE > SUSTAINED_ACCEL_ALLOWANCE
