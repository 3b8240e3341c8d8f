"""The two fleets: hover, steps, tracking, limits, crashes, ground, baseline, determinism."""

from __future__ import annotations

import numpy as np
import pytest

from bench.loop_baseline import LoopFleet
from planner.limits import DroneLimits
from server.sim.disturbances import PositionNoise, Wind
from server.sim.quadrotor import GRAVITY_MPS2, QuadrotorParams
from server.sim.setpoints import SetpointTracks
from server.sim.vehicles import DynamicFleet, KinematicFleet

HOME = np.array([[0.0, 0, 0], [5.0, 0, 0], [10.0, 0, 0]])
ALL3 = np.arange(3)


def _hovering(fly, altitude=10.0, fleet_cls=DynamicFleet, **kwargs):
    """Three drones placed on the ground, flown up to ``altitude`` and left to settle."""
    fleet, tracks = fleet_cls(3, **kwargs), SetpointTracks(3)
    fleet.place(ALL3, HOME)
    tracks.begin(ALL3, HOME, HOME + [0, 0, altitude], 3.0, 0.0)
    flight = fly(fleet, tracks, 0.0, 8.0)
    return fleet, tracks, flight


def test_hover_settles_at_the_altitude_with_thrust_balancing_gravity(fly):
    fleet, _, flight = _hovering(fly, altitude=5.0)
    np.testing.assert_allclose(fleet.pos, HOME + [0, 0, 5.0], atol=0.01)
    assert np.abs(flight.vel[-200:]).max() < 0.01
    weight = QuadrotorParams().mass_kg * GRAVITY_MPS2
    np.testing.assert_allclose(flight.thrust[-200:], weight, rtol=0.01)
    assert not fleet.on_ground.any()


def test_rotors_hover_at_the_speed_that_carries_the_weight(fly):
    fleet, _, _ = _hovering(fly, altitude=5.0)
    params = QuadrotorParams()
    np.testing.assert_allclose(fleet.rotor_speed_radps, params.hover_rotor_speed_radps,
                               rtol=1e-3)
    assert params.max_rotor_speed_radps == pytest.approx(1.5 * params.hover_rotor_speed_radps)
    # equal rotor thrusts make a pure collective thrust; the allocation inverts the mixer
    np.testing.assert_allclose(params.mixer @ np.ones(4), [4.0, 0, 0, 0], atol=1e-15)
    np.testing.assert_allclose(params.allocation @ params.mixer, np.eye(4), atol=1e-12)
    np.testing.assert_allclose(fleet.attitude, np.broadcast_to(np.eye(3), (3, 3, 3)),
                               atol=1e-6)


def test_setpoint_steps_settle_without_overshoot(fly):
    fleet, tracks, _ = _hovering(fly)
    start = fleet.pos.copy()
    step = np.array([[2.0, 0, 0], [0, 0, 2.0], [0, 0, -2.0]])  # east, up, down
    tracks.hold(ALL3, start + step, 8.0)
    flight = fly(fleet, tracks, 8.0, 5.0)
    along = np.einsum("tnk,nk->tn", flight.pos - start, step / 2.0)  # progress, metres
    assert along.max() < 2.0 * 1.05  # documented bound: under 5 % overshoot (measured ~0)
    np.testing.assert_allclose(along[-1], 2.0, atol=0.02)  # settled within 1 %
    reached = np.argmax(along > 1.8, axis=0) * 0.005
    assert np.all(reached < 2.0)  # 90 % of the step within 2 s


@pytest.mark.parametrize("speed", [2.0, 5.0])
def test_straight_goto_tracks_the_setpoint(fly, speed):
    fleet, tracks, _ = _hovering(fly)
    start = fleet.pos.copy()
    goal = start + [[30.0, 0, 0], [20, 20, 0], [15, -10, 5]]
    duration = tracks.begin(ALL3, start, goal, speed, 8.0)
    flight = fly(fleet, tracks, 8.0, duration.max() + 3.0)
    assert flight.error.max() < 0.1  # documented bound (measured about 0.075 m)
    np.testing.assert_allclose(fleet.pos, goal, atol=0.02)


def test_flown_path_keeps_near_the_limits(fly):
    limits = DroneLimits()
    fleet, tracks, _ = _hovering(fly)
    start = fleet.pos.copy()
    goal = start + [[60.0, 0, 0], [0, 0, 25.0], [0, 0, -9.0]]  # flat out east, up, down
    duration = tracks.begin(ALL3, start, goal, 8.0, 8.0)
    flight = fly(fleet, tracks, 8.0, duration.max() + 2.0)
    v = flight.vel
    assert np.hypot(v[:, 0, 0], v[:, 0, 1]).max() < 1.05 * limits.max_speed_horizontal_mps
    assert v[:, 1, 2].max() < 1.05 * limits.max_speed_up_mps
    assert v[:, 2, 2].min() > -1.05 * limits.max_speed_down_mps
    # The trapezoid asks for a step in acceleration; the drone tilts within ~0.1 s and then
    # catches up, so its acceleration peaks above the profile's for a moment (documented:
    # below 1.8x the limit at any instant, below 1.3x averaged over half a second).
    acc = np.diff(v, axis=0) / 0.005
    assert np.linalg.norm(acc, axis=2).max() < 1.8 * limits.max_accel_mps2
    half = (v[100:] - v[:-100]) / 0.5
    assert np.linalg.norm(half, axis=2).max() < 1.3 * limits.max_accel_mps2


def test_crashed_drone_falls_and_stays_on_the_ground(fly):
    fleet, tracks, _ = _hovering(fly)
    fleet.crash([1])
    flight = fly(fleet, tracks, 8.0, 3.0)
    z = flight.pos[:, 1, 2]
    landed = (np.argmax(z <= 0.0) + 1) * 0.005
    # Falling 10 m against the linear vertical drag c (terminal speed m g / c = 11.3 m/s):
    # z(t) = v_t t - v_t tau (1 - exp(-t / tau)), tau = m / c. The rotors spin down meanwhile.
    params = QuadrotorParams()
    tau = params.mass_kg / params.drag_coeff[2]
    v_t = GRAVITY_MPS2 * tau
    t = np.linspace(0.0, 3.0, 30001)
    expected = t[np.argmax(v_t * t - v_t * tau * (1 - np.exp(-t / tau)) >= 10.0)]
    assert expected < landed < expected + 0.1
    assert np.all(z >= 0.0)  # never sinks into the ground
    assert np.all(flight.pos[-100:, 1] == flight.pos[-1, 1])  # still, once down
    assert fleet.on_ground[1] and fleet.thrust_n[1] < 1e-9  # rotors spun down
    np.testing.assert_allclose(fleet.pos[[0, 2]], HOME[[0, 2]] + [0, 0, 10], atol=0.01)


def test_landed_drones_sit_still_armed_or_not(fly):
    fleet, tracks = DynamicFleet(3), SetpointTracks(3)
    fleet.place(ALL3, HOME)
    tracks.hold(ALL3, HOME, 0.0)
    flight = fly(fleet, tracks, 0.0, 2.0, armed=np.array([True, False, True]))
    np.testing.assert_array_equal(flight.pos, np.broadcast_to(HOME, flight.pos.shape))
    assert fleet.on_ground.all()


def test_disarming_in_the_air_drops_the_drone(fly):
    fleet, tracks, _ = _hovering(fly, altitude=3.0)
    flight = fly(fleet, tracks, 8.0, 2.0, armed=np.array([True, False, True]))
    assert flight.pos[-1, 1, 2] == 0.0 and flight.pos[-1, 0, 2] > 2.9


def test_loop_baseline_flies_the_same_trajectory():
    n, dt = 4, 0.005
    vector, loop, tracks = DynamicFleet(n), LoopFleet(n), SetpointTracks(n)
    home = np.array([[0.0, 0, 0], [3, 0, 0], [6, 0, 0], [9, 0, 0]])
    vector.place(np.arange(n), home)
    loop.place(np.arange(n), home)
    tracks.begin(np.arange(n), home, home + [[3.0, 1, 4], [0, -2, 5], [1, 1, 1], [0, 0, 0]],
                 [2.0, 3.0, 1.0, 1.0], 0.0)
    armed = np.array([True, True, True, False])
    for k in range(int(1.5 / dt)):
        sp = tracks.sample(k * dt)
        vector.step(dt, *sp, armed)
        loop.step(dt, *sp, armed)
    assert vector.pos[:3, 2].min() > 0.5  # they really flew
    np.testing.assert_allclose(vector.pos, loop.pos, rtol=0, atol=1e-9)
    np.testing.assert_allclose(vector.vel, loop.vel, rtol=0, atol=1e-9)
    np.testing.assert_allclose(vector.battery_pct, loop.battery_pct, rtol=1e-12)


def _windy_noisy_flight(fly, seed):
    wind = Wind(3, steady_mps=(3.0, 0.0, 0.0), gust_std_mps=1.0, seed=seed)
    noise = PositionNoise(3, std_m=0.02, seed=seed + 1)
    return _hovering(fly, wind=wind, noise=noise)[2]


def test_same_seed_same_flight_bit_for_bit(fly):
    a, b = _windy_noisy_flight(fly, 4), _windy_noisy_flight(fly, 4)
    np.testing.assert_array_equal(a.pos, b.pos)
    c = _windy_noisy_flight(fly, 5)
    assert np.abs(a.pos - c.pos).max() > 1e-3


def test_steady_wind_pushes_a_hovering_drone_by_the_documented_offset(fly):
    fleet, _, _ = _hovering(fly, wind=Wind(3, steady_mps=(5.0, 0.0, 0.0)))
    params, drift = QuadrotorParams(), fleet.pos[:, 0] - HOME[:, 0]
    expected = params.drag_coeff[0] * 5.0 / (params.mass_kg * 2.0 * 8.0)  # c w / (m kp kv)
    np.testing.assert_allclose(drift, expected, rtol=0.05)
    calm, _, _ = _hovering(fly)
    np.testing.assert_allclose(calm.pos, HOME + [0, 0, 10], atol=0.01)  # off by default


def test_position_noise_jitters_the_hover_within_its_size(fly):
    _, _, flight = _hovering(fly, noise=PositionNoise(3, std_m=0.02, seed=2))
    still = flight.pos[-400:] - (HOME + [0, 0, 10])  # the last 2 s of hover
    assert 1e-4 < still.std() < 0.02  # it moves, but the loop filters most of the noise
    assert np.abs(still).max() < 0.1
    assert DynamicFleet(3).noise is None and DynamicFleet(3).wind is None  # off by default


@pytest.mark.parametrize("fleet_cls", [DynamicFleet, KinematicFleet])
def test_battery_drains_at_hover_power(fly, fleet_cls):
    fleet, _, _ = _hovering(fly, fleet_cls=fleet_cls)
    params = QuadrotorParams()
    before = fleet.battery_pct.copy()
    tracks = SetpointTracks(3)
    tracks.hold(ALL3, fleet.pos.copy(), 0.0)
    fly(fleet, tracks, 0.0, 10.0)
    expected = 10.0 * params.hover_power_w / (params.battery_wh * 3600) * 100
    np.testing.assert_allclose(before - fleet.battery_pct, expected, rtol=0.01)
    assert 15 * 60 < params.battery_wh * 3600 / params.hover_power_w < 25 * 60


def test_kinematic_fleet_flies_the_setpoint_exactly(fly):
    """On its track a drone ends every step at the setpoint of the step's end, bit for bit,
    at 200 Hz and at 25 Hz (phase corners inside steps); a crashed one falls."""
    fleet, tracks, flight = _hovering(fly, fleet_cls=KinematicFleet)
    np.testing.assert_array_equal(flight.pos, flight.sp_pos)
    fleet, tracks = KinematicFleet(3), SetpointTracks(3)
    fleet.place(ALL3, HOME)
    tracks.begin(ALL3, HOME, HOME + [[0, 0, 7.0], [9.0, 0, 2.0], [0, -4.0, 1.0]], 3.0, 0.0)
    flight = fly(fleet, tracks, 0.0, 6.0, dt_s=0.04)
    np.testing.assert_array_equal(flight.pos, flight.sp_pos)
    np.testing.assert_array_equal(flight.vel, [tracks.sample(t)[1] for t in flight.t])
    with pytest.raises(ValueError, match="end="):
        fleet.step(0.04, *tracks.sample(6.0), np.ones(3, dtype=bool))
    fleet.crash([0])
    flight = fly(fleet, tracks, 6.0, 3.0)
    assert flight.pos[-1, 0, 2] == 0.0 and np.all(flight.pos[:, 0, 2] >= 0)
    assert np.all(flight.vel[-1, 0] == 0.0)


def test_kinematic_fleet_closes_a_gap_within_the_limits(fly):
    limits = DroneLimits()
    fleet, tracks = KinematicFleet(3, limits=limits), SetpointTracks(3, limits)
    fleet.place(ALL3, HOME)
    tracks.hold(ALL3, HOME + [[30.0, 0, 10], [0, 0, 20], [0, 0, 0]], 0.0)  # a jump
    flight = fly(fleet, tracks, 0.0, 20.0)
    v = flight.vel
    assert np.hypot(v[..., 0], v[..., 1]).max() <= limits.max_speed_horizontal_mps + 1e-9
    assert v[..., 2].max() <= limits.max_speed_up_mps + 1e-9
    assert np.linalg.norm(np.diff(v, axis=0), axis=2).max() / 0.005 <= (
        limits.max_accel_mps2 * (1 + 1e-9))
    np.testing.assert_allclose(fleet.pos, HOME + [[30.0, 0, 10], [0, 0, 20], [0, 0, 0]],
                               atol=1e-6)


def test_a_kinematic_drone_knocked_off_its_track_chases_it_and_rejoins_it_exactly(fly):
    """Put 3 m off in the middle of a 6 m/s goto, a drone closes the gap within the limits,
    is back on the moving setpoint before the goto ends and then follows it bit for bit."""
    limits, dt = DroneLimits(), 0.04
    fleet, tracks = KinematicFleet(3, limits=limits), SetpointTracks(3, limits)
    start = HOME + [0, 0, 10.0]
    fleet.place(ALL3, start)
    duration = tracks.begin(ALL3, start, start + [60.0, 0, 0], 6.0, 0.0)
    fly(fleet, tracks, 0.0, 2.0, dt_s=dt)
    fleet.place([1], fleet.pos[[1]] + [0, 3.0, 0])  # knocked aside, stopped
    flight = fly(fleet, tracks, 2.0, duration.max() - 2.0, dt_s=dt)
    off = flight.error[:, 1] > 0
    assert off[0] and not off[-1] and not flight.error[:, [0, 2]].any()
    back = int(np.flatnonzero(off)[-1]) + 1  # the first step back on the track
    assert flight.t[back] < duration[1] - 1.0
    np.testing.assert_array_equal(flight.pos[back:, 1], flight.sp_pos[back:, 1])
    v = np.concatenate([np.zeros((1, 3)), flight.vel[:, 1]])
    assert np.hypot(v[:, 0], v[:, 1]).max() <= limits.max_speed_horizontal_mps + 1e-9
    assert np.linalg.norm(np.diff(v, axis=0), axis=1).max() <= (
        limits.max_accel_mps2 * dt * (1 + 1e-9))


def test_fleet_calls_check_their_arguments():
    fleet = KinematicFleet(2)
    with pytest.raises(ValueError, match=r"0\.\.1"):
        fleet.place([2], [[0.0, 0.0, 0.0]])
    with pytest.raises(ValueError, match="finite"):
        fleet.place([0], [[np.nan, 0.0, 0.0]])


def test_kinematic_fleet_skipping_drones_at_rest_changes_nothing():
    """Stepping with the tracks' ``settled`` flags (drones at rest are skipped) gives the same
    bits as stepping every drone: through holds, new segments, a crash in a hover, a takeoff
    from rest and a drone put somewhere else."""
    n, dt = 30, 0.04
    rng = np.random.default_rng(4)
    home = np.column_stack([np.arange(n) * 3.0, np.zeros(n), np.zeros(n)])
    skipping, stepping = KinematicFleet(n), KinematicFleet(n)
    tracks = SetpointTracks(n)
    for fleet in (skipping, stepping):
        fleet.place(np.arange(n), home)
    tracks.hold(np.arange(n), home, 0.0)
    armed = np.zeros(n, dtype=bool)
    start, end = (tuple(np.empty((3, n)) for _ in range(3)) for _ in range(2))
    for k in range(220):
        t = k * dt
        if k == 10:  # two thirds take off
            up = np.arange(n)[np.arange(n) % 3 != 0]
            armed[up] = True
            tracks.begin(up, home[up], home[up] + [0, 0, 5.0], 3.0, t)
        if k == 100:  # some hovering drones move on, one crashes in its hover
            ids = np.arange(1, n, 4)
            goal = tracks.goal[ids] + rng.uniform(-3, 3, (ids.size, 3))
            tracks.begin(ids, tracks.goal[ids], goal, 2.0, t)
            for fleet in (skipping, stepping):
                fleet.crash([2])
        if k == 150:  # a drone on the ground is put elsewhere, one at rest takes off
            for fleet in (skipping, stepping):
                fleet.place([3], [[50.0, 5.0, 0.0]])
            armed[6] = True
            tracks.begin([6], home[[6]], home[[6]] + [0, 0, 2.0], 1.0, t)
        # as the engine does: the end buffers of one step are the start buffers of the next
        sp = tracks.sample(t, start)
        skipping.step(dt, *sp, armed, tracks.settled(start), tracks.sample(t + dt, end)[:2])
        start, end = end, start
        stepping.step(dt, *tracks.sample(t), armed, end=tracks.sample(t + dt)[:2])
        for name in ("pos", "vel", "on_ground", "battery_pct"):
            np.testing.assert_array_equal(getattr(skipping, name), getattr(stepping, name),
                                          err_msg=f"{name} at step {k}")
    assert skipping._resting.sum() > n // 2  # most drones were skipped by the end
    assert skipping.on_ground[2] and skipping.pos[6, 2] == pytest.approx(2.0)
