"""The engine: ground-station refusals, command execution, crashes, determinism, finish()."""

from __future__ import annotations

import math
import time

import numpy as np
import pytest

from client_api.protocol import ErrorCode, Goto, Land, Phase, SetLed, Takeoff
from planner.limits import Geofence
from planner.recording import LINK_STATS, DroneState, EventKind, Recording
from server.sim.config import DisturbanceConfig, EngineConfig, LinkConfig
from server.sim.engine import Engine
from server.sim.recorder import Frame


def make(n: int = 4, fidelity: str = "kinematic", **settings: object) -> Engine:
    return Engine(EngineConfig(n_drones=n, seed=7, fidelity=fidelity, **settings))


def done(e: Engine, *statuses, timeout_s: float = 30.0) -> None:
    seqs = [s.seq for s in statuses]
    assert all(s.phase == Phase.QUEUED for s in statuses), statuses
    assert e.run_until(lambda: all(e.status(q).phase == Phase.DONE for q in seqs),
                       timeout_s=timeout_s), [e.status(q) for q in seqs]


def fingerprint(e: Engine) -> tuple:
    """Everything a refused command must leave unchanged."""
    st = e.station
    return (st.planned.airborne.tobytes(), st.planned.pos.tobytes(), st.ready.tobytes(),
            sorted(e.onboard.drones()), len(e.events), e.link.statistics()["sent"].tobytes(),
            e.time_s)


# --------------------------------------------------------------------- refusals
REFUSALS_LANDED = [
    (Goto(drone=0, x_m=1.0, y_m=1.0, z_m=2.0, speed_mps=1.0), ErrorCode.NOT_FLYING, "takeoff"),
    (Land(drone=0), ErrorCode.NOT_FLYING, "takeoff"),
    (Takeoff(drone=0, altitude_m=math.nan), ErrorCode.INVALID_VALUE, "finite"),
    (Takeoff(drone=0, altitude_m=0.0), ErrorCode.INVALID_VALUE, "above the ground"),
    (Takeoff(drone=0, altitude_m=500.0), ErrorCode.GEOFENCE, "geofence"),
    (SetLed(drone=0, r=256, g=0, b=0), ErrorCode.INVALID_VALUE, "0..255"),
    (SetLed(drone=0, r=0, g=-1, b=0), ErrorCode.INVALID_VALUE, "0..255"),
    (SetLed(drone=0, r=0, g=0, b=0, effect="strobe"), ErrorCode.INVALID_VALUE, "rainbow"),
    (SetLed(drone=0, r=0, g=0, b=0, effect="blink", period_s=0.0), ErrorCode.INVALID_VALUE,
     "period"),
    (Takeoff(drone=4, altitude_m=1.0), ErrorCode.BAD_DRONE_ID, "ids 0..3"),
    (Takeoff(drone=-1, altitude_m=1.0), ErrorCode.BAD_DRONE_ID, "ids 0..3"),
]

REFUSALS_FLYING = [  # drone 0 has a takeoff to 2 m queued: it is planned airborne at (x, y, 2)
    (Takeoff(drone=0, altitude_m=3.0), ErrorCode.ALREADY_FLYING, "already flying"),
    (Goto(drone=0, x_m=math.inf, y_m=0.0, z_m=2.0, speed_mps=1.0), ErrorCode.INVALID_VALUE,
     "finite"),
    (Goto(drone=0, x_m=0.0, y_m=0.0, z_m=2.0, speed_mps=math.nan), ErrorCode.INVALID_VALUE,
     "finite"),
    (Goto(drone=0, x_m=150.0, y_m=0.0, z_m=2.0, speed_mps=1.0), ErrorCode.GEOFENCE, "x -100..100"),
    (Goto(drone=0, x_m=0.0, y_m=0.0, z_m=-1.0, speed_mps=1.0), ErrorCode.GEOFENCE, "geofence"),
    (Goto(drone=0, x_m=5.0, y_m=5.0, z_m=2.0, speed_mps=0.0), ErrorCode.SPEED_LIMIT, "above 0"),
    (Goto(drone=0, x_m=5.0, y_m=5.0, z_m=2.0, speed_mps=-2.0), ErrorCode.SPEED_LIMIT, "above 0"),
    (Goto(drone=0, x_m=20.0, y_m=-1.0, z_m=2.0, speed_mps=9.0), ErrorCode.SPEED_LIMIT,
     "at most 8"),
    (Goto(drone=0, x_m=-1.0, y_m=-1.0, z_m=12.0, speed_mps=3.5), ErrorCode.SPEED_LIMIT,
     "at most 3"),  # straight up: the 3 m/s climb limit
    (Goto(drone=0, x_m=-1.0, y_m=-1.0, z_m=1.0, speed_mps=2.5), ErrorCode.SPEED_LIMIT,
     "at most 2"),  # straight down: the 2 m/s descent limit
]


@pytest.mark.parametrize(("command", "code", "hint"), REFUSALS_LANDED + REFUSALS_FLYING,
                         ids=lambda v: getattr(v, "value", None) or getattr(v, "type", None))
def test_every_refusal_returns_its_code_and_changes_nothing(command, code, hint):
    e = make(n=4)
    if (command, code, hint) in REFUSALS_FLYING:
        e.submit(Takeoff(drone=0, altitude_m=2.0))
    before = fingerprint(e)
    status = e.submit(command)
    assert status.phase == Phase.FAILED
    assert status.error.code == code
    assert hint in status.error.message
    assert fingerprint(e) == before
    assert e.status(status.seq) == status


def test_speed_at_the_limit_in_its_direction_is_accepted():
    e = make(n=1)
    e.submit(Takeoff(drone=0, altitude_m=2.0))
    assert e.submit(Goto(drone=0, x_m=10.0, y_m=0.0, z_m=2.0, speed_mps=8.0)).phase == "queued"
    assert e.submit(Goto(drone=0, x_m=10.0, y_m=0.0, z_m=5.0, speed_mps=3.0)).phase == "queued"


def test_validation_uses_the_planned_state_after_queued_commands():
    e = make(n=2)
    assert e.submit(Takeoff(drone=1, altitude_m=2.0)).phase == Phase.QUEUED
    assert e.submit(Land(drone=1)).phase == Phase.QUEUED
    # Once its queued land has run it will be on the ground: goto is refused, takeoff allowed.
    assert e.submit(Goto(drone=1, x_m=0, y_m=0, z_m=2, speed_mps=1)).error.code == "not_flying"
    assert e.submit(Takeoff(drone=1, altitude_m=1.0)).phase == Phase.QUEUED
    # The speed check starts from where the queued goto leaves the drone.
    e.submit(Goto(drone=1, x_m=30.0, y_m=0.0, z_m=1.0, speed_mps=5.0))
    up = e.submit(Goto(drone=1, x_m=30.0, y_m=0.0, z_m=5.0, speed_mps=5.0))
    assert up.error.code == ErrorCode.SPEED_LIMIT


def test_commands_on_crashed_drones_fail_with_crashed():
    e = make(n=2, grid_spacing_m=4.0)
    a, b = e.home_positions
    done(e, e.submit(Takeoff(drone=0, altitude_m=2.0)), e.submit(Takeoff(drone=1, altitude_m=2.0)))
    # Fly them through each other: each to the other's place, at the same height.
    g0 = e.submit(Goto(drone=0, x_m=b[0], y_m=b[1], z_m=2.0, speed_mps=6.0))
    g1 = e.submit(Goto(drone=1, x_m=a[0], y_m=a[1], z_m=2.0, speed_mps=6.0))
    later = e.submit(Land(drone=0))
    e.run_until(lambda: bool(e.fleet.crashed.all()), timeout_s=10)
    assert e.fleet.crashed.tolist() == [True, True]
    (collision,) = [ev for ev in e.events if ev.kind == EventKind.COLLISION]
    assert collision.drones == (0, 1)
    assert collision.data["position_m"][0] == pytest.approx((a[0] + b[0]) / 2, abs=0.2)
    crashes = [ev for ev in e.events if ev.kind == EventKind.CRASH]
    assert sorted(ev.drones[0] for ev in crashes) == [0, 1]
    for s in (g0, g1, later):
        assert e.status(s.seq).phase == Phase.FAILED
    assert e.status(later.seq).error.code == ErrorCode.CRASHED
    refused = e.submit(Takeoff(drone=1, altitude_m=1.0))
    assert refused.error.code == ErrorCode.CRASHED and "crashed" in refused.error.message
    rec = e.finish()
    assert np.all(rec.pos[-1, :, 2] == 0.0)  # they fell and stay down
    assert rec.crashed_ids() == [0, 1]
    assert np.all(rec.led[-1] == 0)
    impacts = rec.events_of(EventKind.GROUND_IMPACT)
    assert sorted(ev.drones[0] for ev in impacts) == [0, 1]
    assert all(ev.data["speed_mps"] > 3.0 for ev in impacts)


def test_kinematic_steps_at_the_record_rate_and_still_catch_a_pass_between_samples():
    e = make(n=2, grid_spacing_m=20.0)
    a, b = e.home_positions
    e.submit(Takeoff(drone=0, altitude_m=2.0))
    e.submit(Takeoff(drone=1, altitude_m=2.0))
    # drone 1 moves 0.28 m aside, then they pass each other at 8 m/s each: 0.64 m per step
    e.submit(Goto(drone=1, x_m=b[0], y_m=b[1] + 0.28, z_m=2.0, speed_mps=1.0))
    e.submit(Goto(drone=0, x_m=b[0], y_m=b[1], z_m=2.0, speed_mps=8.0))
    e.submit(Goto(drone=1, x_m=a[0], y_m=a[1] + 0.28, z_m=2.0, speed_mps=8.0))
    rec = e.finish()
    assert rec.meta["physics_rate_hz"] == rec.meta["sample_rate_hz"] == 25.0
    # a sample at every step, and at none of them were the spheres touching ...
    gap = np.linalg.norm(rec.pos[:, 0] - rec.pos[:, 1], axis=1)
    assert gap.min() > 2 * e.config.collision_radius_m
    # ... yet they touched within a step
    (collision,) = rec.events_of(EventKind.COLLISION)
    assert collision.drones == (0, 1)


# -------------------------------------------------------------- flying commands
@pytest.mark.parametrize("fidelity", ["kinematic", "dynamic"])
def test_takeoff_goto_land_run_in_order_and_done_means_there(fidelity):
    e = make(n=1, fidelity=fidelity)
    home = e.home_positions[0]
    t = e.submit(Takeoff(drone=0, altitude_m=2.0))
    g = e.submit(Goto(drone=0, x_m=3.0, y_m=4.0, z_m=2.0, speed_mps=2.0))
    done(e, t)
    assert e.fleet.pos[0] == pytest.approx([home[0], home[1], 2.0], abs=0.1)
    assert e.status(g.seq).phase in (Phase.QUEUED, Phase.DELIVERED)
    done(e, g)
    st = e.status(g.seq)
    # Delivered while the takeoff ran, it waited on board; then 5 m at 2 m/s with 4 m/s^2
    # ramps: 2.5 s + 0.5 s. DONE is heard in the telemetry of a frame (2 ms) later.
    assert st.delivered_at_s < e.status(t.seq).done_at_s
    assert st.done_at_s - e.status(t.seq).done_at_s == pytest.approx(3.0, abs=0.03)
    assert e.fleet.pos[0] == pytest.approx([3.0, 4.0, 2.0], abs=0.1)
    assert e.state[0] == DroneState.FLYING and e.is_idle()
    done(e, e.submit(Land(drone=0)))
    assert e.state[0] == DroneState.LANDED and not e.armed[0]
    assert e.fleet.pos[0, 2] == pytest.approx(0.0, abs=0.02)
    assert e.telemetry(0).state == "landed"


def test_set_led_takes_effect_on_delivery_even_while_a_goto_runs():
    e = make(n=1)
    done(e, e.submit(Takeoff(drone=0, altitude_m=2.0)))
    g = e.submit(Goto(drone=0, x_m=20.0, y_m=0.0, z_m=2.0, speed_mps=2.0))
    led = e.submit(SetLed(drone=0, r=10, g=20, b=30))
    done(e, led)
    assert e.status(g.seq).phase == Phase.DELIVERED  # still flying
    assert e.leds.shown(e.time_s)[0].tolist() == [10, 20, 30]


def test_frame_listener_gets_frames_at_the_record_rate():
    e = make(n=3)
    frames: list[Frame] = []
    e.add_frame_listener(frames.append)
    e.advance(1.0)
    assert len(frames) == 25
    assert np.allclose(np.diff([f.t_s for f in frames]), 0.04)
    f = frames[-1]
    assert f.pos.shape == (3, 3) and f.pos.dtype == np.float32
    assert f.led.dtype == np.uint8 and f.state.dtype == np.uint8 and f.state.shape == (3,)


# ------------------------------------------------------------------ finish()
def test_finish_stops_when_every_drone_is_idle():
    e = make(n=3)
    for i in range(3):
        e.submit(Takeoff(drone=i, altitude_m=1.0 + i))
    e.submit(Land(drone=2))
    rec = e.finish()
    assert rec.meta["stopped_by"] == "idle"
    assert rec.state[-1].tolist() == [DroneState.FLYING, DroneState.FLYING, DroneState.LANDED]
    assert 3.0 < rec.t[-1] < 6.0  # climb 3 m and come back down, no more
    assert e.finish() is rec
    assert e.submit(Land(drone=0)).error.code == ErrorCode.TIME_LIMIT


def test_finish_stops_at_the_time_limit_and_fails_what_is_left():
    e = make(n=1, time_limit_s=3.0)
    e.submit(Takeoff(drone=0, altitude_m=2.0))
    g = e.submit(Goto(drone=0, x_m=90.0, y_m=0.0, z_m=2.0, speed_mps=2.0))
    rec = e.finish()
    assert rec.meta["stopped_by"] == "time_limit"
    assert rec.t[-1] == pytest.approx(3.0)
    assert [ev.kind for ev in rec.events].count(EventKind.TIME_LIMIT) == 1
    assert e.status(g.seq).error.code == ErrorCode.TIME_LIMIT
    assert e.time_limit_reached


def test_run_until_honours_timeout_and_advance_moves_the_clock():
    e = make(n=1)  # kinematic: 25 Hz steps of 0.04 s
    assert e.run_until(lambda: False, timeout_s=0.52) is False
    assert e.time_s == pytest.approx(0.52)
    e.advance(0.24)
    assert e.time_s == pytest.approx(0.76)
    e.advance(0.05)  # time moves in whole steps: the first boundary at or after the end
    assert e.time_s == pytest.approx(0.84)
    with pytest.raises(ValueError, match="finite time"):
        e.advance(-1.0)


def test_realtime_factor_paces_to_the_wall_clock():
    e = make(n=2, realtime_factor=4.0)
    start = time.perf_counter()
    e.advance(0.6)
    assert time.perf_counter() - start >= 0.6 / 4.0 - 0.01


# --------------------------------------------------------------- determinism
def _show(fidelity: str, seed: int) -> Recording:
    cfg = EngineConfig(n_drones=9, seed=seed, fidelity=fidelity,
                       link=LinkConfig(loss_prob=0.25, loss_model="gilbert_elliott"),
                       disturbances=DisturbanceConfig(wind_mps=(1.0, 0.0, 0.0),
                                                      gust_std_mps=0.5, sensor_noise_m=0.01))
    e = Engine(cfg)
    for i in range(9):
        e.submit(Takeoff(drone=i, altitude_m=2.0))
        e.submit(SetLed(drone=i, r=200, g=10 * i, b=0, effect="pulse"))
        x, y, _ = e.home_positions[i]
        e.submit(Goto(drone=i, x_m=-x, y_m=-y, z_m=3.0 + i, speed_mps=3.0))
        e.submit(Land(drone=i))
    return e.finish()


@pytest.mark.parametrize("fidelity", ["kinematic", "dynamic"])
def test_same_seed_gives_the_same_recording_bit_for_bit(fidelity):
    a, b = _show(fidelity, 11), _show(fidelity, 11)
    for name in ("t", "pos", "vel", "led", "state"):
        assert np.array_equal(getattr(a, name), getattr(b, name)), name
    assert a.events == b.events
    assert a.link.keys() == b.link.keys()
    assert all(np.array_equal(a.link[k], b.link[k]) for k in a.link)
    assert a.meta == b.meta
    c = _show(fidelity, 12)
    assert not np.array_equal(a.link["lost"], c.link["lost"])


def test_recording_meta_and_link_statistics():
    e = Engine(EngineConfig(n_drones=9, seed=1, fidelity="kinematic",
                            link=LinkConfig(loss_prob=0.25, max_retries=20)))
    for i in range(9):
        e.submit(Takeoff(drone=i, altitude_m=2.0))
        e.submit(SetLed(drone=i, r=1, g=2, b=3))
        e.submit(Land(drone=i))
    rec = e.finish()
    m = rec.meta
    assert m["seed"] == 1 and m["fidelity"] == "kinematic" and m["physics_rate_hz"] == 25.0
    assert m["sample_rate_hz"] == 25.0 and m["link"]["loss_prob"] == 0.25
    assert m["link"]["frame_s"] == pytest.approx(0.010) and m["stopped_by"] == "idle"
    assert m["limits"]["max_speed_up_mps"] == 3.0 and "software_version" in m
    assert set(LINK_STATS) <= set(rec.link)
    assert rec.link["delivered"].tolist() == [3] * 9 and rec.link["failed"].sum() == 0
    assert rec.link["lost"].sum() > 0 and rec.link["resent"].sum() > 0
    # queued behind the takeoff, later commands wait longer than a frame
    assert np.all(rec.link["latency_mean_s"] > 0.002)


def test_geofence_breach_is_an_event():
    e = make(n=1, geofence=Geofence(min_xyz=(-50, -50, 0), max_xyz=(50, 50, 2.0)))
    done(e, e.submit(Takeoff(drone=0, altitude_m=2.0)))
    e.fleet.pos[0, 2] = 2.5  # a gust lifts it over the ceiling
    e.advance(0.1)
    (ev,) = [ev for ev in e.events if ev.kind == EventKind.GEOFENCE_BREACH]
    assert ev.drones == (0,) and ev.data["position_m"][2] > 2.0


# ------------------------------------------------------------------- config
def test_config_from_env_reads_every_variable():
    cfg = EngineConfig.from_env({"SHOWLAB_DRONES": "32", "SHOWLAB_SEED": "4",
                                 "SHOWLAB_FIDELITY": "kinematic", "SHOWLAB_LOSS": "0.3",
                                 "SHOWLAB_LATENCY_MS": "5", "SHOWLAB_TIME_LIMIT": "90"})
    assert (cfg.n_drones, cfg.seed, cfg.fidelity, cfg.time_limit_s) == (32, 4, "kinematic", 90)
    assert cfg.link.loss_prob == 0.3 and cfg.link.latency_s == pytest.approx(0.005)
    assert cfg.physics_dt_s == pytest.approx(0.04)
    assert EngineConfig.from_env({}) == EngineConfig()


@pytest.mark.parametrize(("var", "value", "hint"), [
    ("SHOWLAB_DRONES", "many", "whole number"),
    ("SHOWLAB_DRONES", "0", "n_drones"),
    ("SHOWLAB_FIDELITY", "fast", "'dynamic' or 'kinematic'"),
    ("SHOWLAB_LOSS", "1.5", "loss_prob"),
    ("SHOWLAB_LATENCY_MS", "soon", "milliseconds"),
])
def test_config_from_env_names_the_bad_variable(var, value, hint):
    with pytest.raises(ValueError, match=hint):
        EngineConfig.from_env({var: value})


def test_config_refuses_recording_faster_than_the_physics():
    with pytest.raises(ValueError, match="faster than the physics"):
        EngineConfig(fidelity="kinematic", physics_rate_hz=25.0, record_rate_hz=60.0)
    assert EngineConfig(fidelity="kinematic", physics_rate_hz=100.0, record_rate_hz=60.0)
    # by default the kinematic model steps at the record rate, never below 25 Hz
    assert EngineConfig(fidelity="kinematic", record_rate_hz=60.0).physics_dt_s == 1.0 / 60.0
    assert EngineConfig(fidelity="kinematic", record_rate_hz=5.0).physics_dt_s == 1.0 / 25.0


def test_home_positions_are_a_centred_row_major_grid():
    cfg = EngineConfig(n_drones=5, grid_spacing_m=2.0)
    home = cfg.home_positions()
    assert home.tolist() == [[-2, -1, 0], [0, -1, 0], [2, -1, 0], [-2, 1, 0], [0, 1, 0]]


def test_scalar_speed_cap_agrees_with_the_planners():
    from planner.limits import DroneLimits
    from planner.profiles import max_speed_along
    from server.sim.commands import max_path_speed

    rng = np.random.default_rng(0)
    deltas = rng.normal(size=(200, 3)) * rng.choice([0.0, 1.0], size=(200, 3))
    limits = DroneLimits()
    for d in deltas:
        length = np.linalg.norm(d)
        expected = max_speed_along(d / length if length else d, limits)[0]
        assert max_path_speed(d, limits) == pytest.approx(expected, rel=1e-12)


def test_realtime_pacing_does_not_race_after_a_pause():
    e = make(n=2, realtime_factor=2.0)
    e.advance(0.2)
    time.sleep(0.5)  # the script thinks for a while
    start = time.perf_counter()
    e.advance(0.4)
    assert time.perf_counter() - start >= 0.4 / 2.0 - 0.02

