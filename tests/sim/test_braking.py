"""A drone stopped mid-move (the show's own landing after an early stop, or a failsafe) brakes
within its limits: the setpoint stays continuous, and the flight passes the report's checks."""

from __future__ import annotations

import numpy as np
import pytest

from client_api.protocol import Goto, Takeoff
from planner.limits import DroneLimits
from planner.recording import EventKind
from planner.report import build_report
from server.sim.config import EngineConfig
from server.sim.engine import Engine
from server.sim.setpoints import SetpointTracks


def test_brake_continues_the_setpoint_and_slows_at_the_acceleration_limit():
    limits = DroneLimits()
    tracks = SetpointTracks(2, limits)
    tracks.begin(np.array([0, 1]), np.zeros((2, 3)), np.array([[30.0, 0, 5], [0, 0, 5]]),
                 np.array([6.0, 1.0]), 0.0)
    tracks.hold(np.array([1]), np.array([[1.0, 2.0, 3.0]]), 0.0)
    t = 4.0
    pos0, vel0, _ = (a.copy() for a in tracks.sample(t))
    stop_s = tracks.brake(np.array([0, 1]), t)
    pos1, vel1, _ = tracks.sample(t)
    np.testing.assert_allclose(pos1, pos0, atol=1e-9)
    np.testing.assert_allclose(vel1, vel0, atol=1e-9)
    speed = float(np.linalg.norm(vel0[0]))
    assert stop_s == pytest.approx([t + speed / limits.max_accel_mps2, t])
    times = np.linspace(t, stop_s[0] + 1.0, 200)
    samples = [tracks.sample(s) for s in times]
    v = np.array([np.linalg.norm(vel[0]) for _, vel, _ in samples])
    assert np.all(np.diff(v) <= 1e-9) and v[-1] == 0.0  # the speed only falls, to rest
    dv = np.diff(v) / np.diff(times)
    assert dv.min() >= -limits.max_accel_mps2 * (1 + 1e-9)
    rest = samples[-1][0][0]
    np.testing.assert_allclose(rest, pos0[0] + vel0[0] * speed / (2 * limits.max_accel_mps2),
                               atol=1e-9)  # straight on, v^2 / 2a further


def cruising_engine(fidelity: str, goal_x_m: float) -> Engine:
    """One drone 4 s into an 8 m/s goto along x, 3 m up: well past its speed ramp."""
    engine = Engine(EngineConfig(n_drones=1, fidelity=fidelity, seed=2))
    engine.submit(Takeoff(drone=0, altitude_m=3.0))
    engine.advance(4.0)
    engine.submit(Goto(drone=0, x_m=goal_x_m, y_m=0.0, z_m=3.0, speed_mps=8.0))
    engine.advance(4.0)
    assert np.linalg.norm(engine.fleet.vel[0]) > 6.0
    return engine


@pytest.mark.parametrize("fidelity", ["dynamic", "kinematic"])
def test_the_shows_own_landing_mid_move_keeps_every_limit(fidelity):
    engine = cruising_engine(fidelity, goal_x_m=40.0)
    recording = engine.finish(land_reason="error")
    (landing,) = recording.events_of(EventKind.AUTO_LAND)
    report = build_report(recording)
    assert recording.state[-1, 0] == 0 and report.accel_within_limits, report.warnings
    assert report.speed_within_limits
    assert "limits_exceeded" not in {w.code for w in report.warnings}
    assert recording.pos[-1, 0, 0] == pytest.approx(
        recording.pos[np.searchsorted(recording.t, landing.t_s), 0, 0] + 8.0 ** 2 / 8.0, abs=1.0)


@pytest.mark.parametrize("fidelity", ["dynamic", "kinematic"])
def test_a_failsafe_mid_move_brakes_within_the_limits(fidelity):
    engine = cruising_engine(fidelity, goal_x_m=60.0)
    engine.link.channel.set_loss_prob(1.0)  # the radio goes dead while the drone cruises
    recording = engine.finish()
    assert recording.events_of(EventKind.FAILSAFE) and recording.state[-1, 0] == 0
    report = build_report(recording)
    assert report.accel_within_limits and report.speed_within_limits, report.warnings
