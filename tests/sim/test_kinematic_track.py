"""The kinematic fidelity's recording is the planner's trapezoid, sampled: at every recorded
sample a drone on its track is where :mod:`planner.profiles` puts its setpoint, so a compliant
flight never exceeds a limit, not even across a phase corner that falls inside a step."""

from __future__ import annotations

import numpy as np

from client_api.protocol import Goto, Land, Phase, Takeoff
from planner.limits import DroneLimits
from planner.profiles import Trapezoid, axis_limited_speed
from server.sim.config import EngineConfig
from server.sim.engine import Engine

LIMITS = DroneLimits()
#: Each drone's flight after its takeoff to 5 m: (offset from where it is, path speed m/s,
#: capped where an axis limit asks for less).
#: Directions along x, y and diagonals, a climb at the up limit, a descent at the down limit,
#: a long cruise at 8 m/s, a 3-D diagonal capped by its climb, short hops that never cruise.
ROUTES = [
    [((40.0, 0.0, 0.0), 8.0), ((0.0, 0.0, 12.0), 3.0), ((0.0, 0.0, -10.0), 2.0),
     ((-7.0, 5.0, 0.0), 5.0), ((0.3, 0.1, 0.0), 8.0)],
    [((0.0, -30.0, 0.0), 8.0), ((9.0, 9.0, 6.0), 8.0), ((-5.0, 0.0, -4.0), 8.0),
     ((0.0, 0.05, 0.0), 1.0)],
    [((-12.0, -12.0, 0.0), 7.5), ((3.0, 0.0, 3.0), 2.5), ((20.0, 10.0, -3.0), 8.0)],
]


def _fly_routes() -> tuple[Engine, list[list[tuple]]]:
    """Fly :data:`ROUTES` (and land) at the kinematic fidelity, 25 Hz; return the engine and
    every segment it began per drone: ``(t0_s, start, goal, speed)``."""
    engine = Engine(EngineConfig(n_drones=len(ROUTES), seed=3, fidelity="kinematic",
                                 record_rate_hz=25.0))
    assert engine.dt_s == 1 / 25
    segments: list[list[tuple]] = [[] for _ in ROUTES]
    begin = engine.tracks.begin

    def logged_begin(ids, start, goal, speed_mps, t0_s):
        speeds = np.broadcast_to(speed_mps, np.shape(ids))
        for i, s, g, v in zip(ids, start, goal, speeds, strict=True):
            segments[int(i)].append((t0_s, np.array(s), np.array(g), float(v)))
        return begin(ids, start, goal, speed_mps, t0_s)

    engine.tracks.begin = logged_begin
    statuses = []
    for d, route in enumerate(ROUTES):
        statuses.append(engine.submit(Takeoff(drone=d, altitude_m=5.0)))
        here = engine.home_positions[d] + [0.0, 0.0, 5.0]
        for offset, speed in route:
            here = here + offset
            direction = np.array(offset) / np.linalg.norm(offset)
            speed = float(axis_limited_speed(direction[None], speed, LIMITS)[0])
            statuses.append(engine.submit(Goto(drone=d, x_m=here[0], y_m=here[1], z_m=here[2],
                                               speed_mps=speed)))
        statuses.append(engine.submit(Land(drone=d)))
    assert all(s.phase is Phase.QUEUED for s in statuses), statuses
    return engine, segments


def _planned(segments: list[tuple], home: np.ndarray, t: np.ndarray
             ) -> tuple[np.ndarray, np.ndarray]:
    """Position and velocity (T,3) of one drone's setpoint at times ``t`` (T,), from the
    planner's profiles: the last segment begun before each time, else at rest at home."""
    pos = np.tile(home, (t.size, 1))
    vel = np.zeros((t.size, 3))
    for t0, start, goal, speed in segments:
        length = float(np.linalg.norm(goal - start))
        direction = (goal - start) / length if length > 0 else np.zeros(3)
        capped = axis_limited_speed(direction[None], speed, LIMITS)[0]
        s, s_dot, _ = Trapezoid.of(length, capped, LIMITS.max_accel_mps2).sample(t - t0)
        after = t > t0
        pos[after] = start + s[after, None] * direction
        vel[after] = s_dot[after, None] * direction
    return pos, vel


def test_a_compliant_kinematic_flight_is_the_trapezoid_sampled_and_within_every_limit():
    engine, segments = _fly_routes()
    recording = engine.finish()
    t, pos, vel = recording.t, recording.pos.astype(np.float64), recording.vel.astype(np.float64)
    assert recording.meta["fidelity"] == "kinematic" and t[-1] > 20.0
    assert np.allclose(np.diff(t)[:-1], 0.04)
    for d, flown in enumerate(segments):
        assert len(flown) == len(ROUTES[d]) + 2  # takeoff, the gotos, land
        want_pos, want_vel = _planned(flown, engine.home_positions[d], t)
        np.testing.assert_allclose(pos[:, d], want_pos, rtol=0, atol=2e-5, err_msg=f"drone {d}")
        np.testing.assert_allclose(vel[:, d], want_vel, rtol=0, atol=2e-6, err_msg=f"drone {d}")
    rounding = 1e-5  # float32 samples
    horizontal = np.hypot(vel[..., 0], vel[..., 1])
    assert horizontal.max() <= LIMITS.max_speed_horizontal_mps + rounding
    assert vel[..., 2].max() <= LIMITS.max_speed_up_mps + rounding
    assert (-vel[..., 2]).max() <= LIMITS.max_speed_down_mps + rounding
    accel = np.linalg.norm(np.diff(vel, axis=0), axis=2) / np.diff(t)[:, None]
    assert accel.max() <= LIMITS.max_accel_mps2 + rounding / 0.04
    # the flight did use every limit: the checks are not passing because nothing moved
    assert horizontal.max() > LIMITS.max_speed_horizontal_mps - rounding
    assert vel[..., 2].max() > LIMITS.max_speed_up_mps - rounding
    assert (-vel[..., 2]).max() > LIMITS.max_speed_down_mps - rounding
    assert accel.max() > 0.99 * LIMITS.max_accel_mps2
