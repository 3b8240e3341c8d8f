"""set_velocity: the limits hold, the drone hovers after the timeout, a ground-sent setpoint
takes effect one link delay later (a lost one never), goto and velocity mode end each other,
both fidelities; the recording of a velocity flight is deterministic for a seed."""

from __future__ import annotations

import numpy as np
import pytest

from client_api.errors import DroneIdError, InvalidValueError, NotFlyingError
from planner.limits import DroneLimits, Geofence
from server.sim.config import LinkConfig
from tests.reactive.conftest import airborne, make_show


def _engine(show):
    return show.transport.engine


@pytest.mark.parametrize("fidelity", ["kinematic", "dynamic"])
def test_the_drone_flies_the_setpoint_within_its_limits(fidelity):
    limits = DroneLimits()
    show = make_show("local", n_drones=1, fidelity=fidelity)
    (drone,) = airborne(show)
    for _ in show.control_loop(0.1, duration_s=6.0):
        drone.set_velocity(30.0, 0.0, 10.0)  # far beyond both speed limits
    recording = show.finish()
    vel = recording.vel[:, 0].astype(np.float64)
    speeds = np.hypot(vel[:, 0], vel[:, 1])
    accels = np.linalg.norm(np.diff(vel, axis=0), axis=1) / np.diff(recording.t)
    tol = 1.02 if fidelity == "kinematic" else 1.15  # the rigid body overshoots a little
    assert speeds.max() <= limits.max_speed_horizontal_mps * tol
    assert vel[:, 2].max() <= limits.max_speed_up_mps * tol
    assert speeds.max() >= 0.95 * limits.max_speed_horizontal_mps  # it does fly the setpoint
    if fidelity == "kinematic":
        assert accels.max() <= limits.max_accel_mps2 * 1.001


def test_the_geofence_holds_whatever_the_setpoints():
    fence = Geofence(min_xyz=(-10.0, -10.0, 0.0), max_xyz=(10.0, 10.0, 8.0))
    show = make_show("local", n_drones=1, fidelity="kinematic", geofence=fence)
    (drone,) = airborne(show)
    for _ in show.control_loop(0.1, duration_s=15.0):
        drone.set_velocity(0.0, 5.0, 3.0)
    recording = show.finish()
    assert recording.pos[:, 0, 1].max() <= 10.0 and recording.pos[:, 0, 2].max() <= 8.0
    assert recording.pos[:, 0, 1].max() > 9.0  # it got close
    assert not any(e.kind == "geofence_breach" for e in recording.events)


@pytest.mark.parametrize("fidelity", ["kinematic", "dynamic"])
def test_without_setpoints_for_the_timeout_the_drone_brakes_to_a_hover(fidelity):
    show = make_show("local", n_drones=1, fidelity=fidelity)
    (drone,) = airborne(show)
    for _ in show.control_loop(0.1, duration_s=3.0):
        drone.set_velocity(2.0, 0.0, 0.0)
    last_s = show.time_s
    show.sleep(0.45)  # within the timeout (0.5 s): still flying at 2 m/s
    assert drone.get_telemetry().velocity_mps[0] == pytest.approx(2.0, abs=0.15)
    show.sleep(2.5)  # past it: braked at the acceleration limit (2 m/s in 0.5 s) to rest
    telemetry = drone.get_telemetry()
    assert np.linalg.norm(telemetry.velocity_mps) < 0.05 and telemetry.state == "flying"
    assert _engine(show).is_idle() and show.time_s - last_s < 3.1


def test_a_ground_setpoint_takes_effect_one_link_delay_later():
    latency = 0.2
    show = make_show("local", n_drones=2, fidelity="kinematic", physics_rate_hz=200.0,
                     link=LinkConfig(latency_s=latency, slot_s=0.01))
    drones = airborne(show)
    show.sleep(0.123)
    engine = _engine(show)
    sent_s = show.time_s
    slot_s = engine.link.schedule.first_slot_at_or_after(1, sent_s)
    drones[1].set_velocity(1.0, 0.0, 0.0)
    moving_s = None
    while moving_s is None and show.time_s < sent_s + 1.0:
        show.sleep(0.005)
        if engine.fleet.vel[1, 0] > 0:
            moving_s = show.time_s
    # it starts at the first physics step after its arrival: slot + latency
    assert slot_s + latency <= moving_s - 0.005 + 1e-9 <= slot_s + latency + 0.005 + 1e-9
    assert engine.velocity.applied[1] == 1


def test_a_lost_setpoint_is_not_applied_at_all():
    show = make_show("local", n_drones=1, fidelity="kinematic", link=LinkConfig(loss_prob=0.0))
    (drone,) = airborne(show)
    engine = _engine(show)
    engine.link.channel.set_loss_prob(1.0)  # jam the link: every packet is lost
    drone.set_velocity(1.0, 0.0, 0.0)
    show.sleep(1.0)
    assert engine.link.stream.sent[0] == 1 and engine.link.stream.lost[0] == 1
    assert engine.velocity.applied[0] == 0 and np.abs(engine.fleet.vel[0]).max() == 0.0


def test_a_goto_ends_velocity_mode_and_a_setpoint_ends_a_goto():
    show = make_show("local", n_drones=1, fidelity="kinematic")
    (drone,) = airborne(show)
    for _ in show.control_loop(0.1, duration_s=2.0):
        drone.set_velocity(2.0, 0.0, 0.0)
    drone.goto(0.0, 0.0, 3.0)  # brakes out of velocity mode, then flies the goto
    assert drone.get_position() == pytest.approx((0.0, 0.0, 3.0), abs=1e-6)
    handle = drone.goto(0.0, 20.0, 3.0, wait=False)
    show.sleep(1.0)
    drone.set_velocity(0.0, 0.0, 0.0)
    handle.wait(timeout=1.0)  # reported done when the setpoint took over
    assert drone.get_position()[1] < 5.0


def test_bad_setpoints_are_refused(transport_kind):
    show = make_show(transport_kind, n_drones=1)
    drone = show.connect(0)
    with pytest.raises(NotFlyingError, match="take off first"):
        drone.set_velocity(1.0, 0.0, 0.0)
    drone.takeoff(1.0)
    for bad in [(float("nan"), 0, 0), (1, "fast", 0), (float("inf"), 0, 0), (True, 0, 0)]:
        with pytest.raises(InvalidValueError, match="finite numbers"):
            drone.set_velocity(*bad)
    with pytest.raises(InvalidValueError, match="fixed heading"):
        drone.set_velocity(0, 0, 0, yaw_rate=0.5)
    with pytest.raises(DroneIdError):
        show.transport.set_velocity(3, (0.0, 0.0, 0.0))


def _velocity_flight(seed: int):
    show = make_show("local", n_drones=3, seed=seed, link=LinkConfig(loss_prob=0.3))
    drones = airborne(show)
    for tick in show.control_loop(0.1, duration_s=4.0):
        for d in drones:
            d.set_velocity(np.cos(tick.t_s + d.id), np.sin(tick.t_s), 0.2 * d.id)
    return show.finish()


def test_the_recording_of_a_velocity_flight_is_deterministic_for_a_seed():
    a, b, c = (_velocity_flight(s) for s in (5, 5, 6))
    assert np.array_equal(a.pos, b.pos) and np.array_equal(a.vel, b.vel)
    assert not np.array_equal(a.pos, c.pos)


def test_land_and_failsafe_end_velocity_mode_from_the_reference():
    show = make_show("local", n_drones=2, fidelity="kinematic",
                     link=LinkConfig(failsafe_timeout_s=1.0))
    drones = airborne(show)
    engine = _engine(show)
    for _ in show.control_loop(0.1, duration_s=1.0):
        for d in drones:
            d.set_velocity(1.5, 0.0, 0.0)
    drones[0].land()  # brakes to rest, then descends
    assert drones[0].get_telemetry().state == "landed"
    assert not engine.velocity.active[0]
    drones[1].set_velocity(1.5, 0.0, 0.0)
    show.sleep(0.3)
    engine.link.channel.set_loss_prob(1.0)  # silence: drone 1 fails safe while flying on
    show.sleep(1.5)
    assert engine.failsafe[1]  # failsafe: braked to a hover, then lands
    assert not engine.velocity.active[1]
    recording = show.finish()
    vel = recording.vel[:, 1].astype(np.float64)
    accel = np.linalg.norm(np.diff(vel, axis=0), axis=1) / np.diff(recording.t)
    assert accel.max() <= DroneLimits().max_accel_mps2 * 1.001  # braked, never jumped
    assert recording.pos[-1, 1, 2] == pytest.approx(0.0, abs=1e-6)
