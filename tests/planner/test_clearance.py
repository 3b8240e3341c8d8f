"""Drone-obstacle clearance in the report: exact between samples, against dense sampling, and a
recording without obstacles scores as before."""

from __future__ import annotations

import numpy as np
import pytest

from planner.clearance import obstacle_clearance
from planner.obstacles import (
    Cylinder,
    ObstacleSet,
    Sphere,
    Waypoint,
    obstacles_to_json,
    surface,
)
from planner.recording import DroneState, Event, EventKind, Recording
from planner.report import build_report

R = 0.15


def _recording(pos: np.ndarray, obstacles, state: np.ndarray | None = None,
               dt_s: float = 1.0, events=()) -> Recording:
    t_len, n = pos.shape[:2]
    state = np.full((t_len, n), DroneState.FLYING) if state is None else state
    meta = {} if obstacles is None else {"obstacles": obstacles_to_json(obstacles)}
    return Recording(t=np.arange(t_len) * dt_s, pos=pos, vel=np.zeros_like(pos),
                     led=np.zeros((t_len, n, 3)), state=state, meta=meta, events=list(events))


def _pass_by_pole() -> tuple[np.ndarray, list[Cylinder]]:
    """Drone 0 flies past a pole 0.5 m off its axis, closest at x = 0.05 (between samples);
    drone 1 hovers 40 m away."""
    pos = np.zeros((11, 2, 3))
    pos[:, 0] = np.stack([np.linspace(-5, 5, 11), np.full(11, 0.5), np.full(11, 5.0)], axis=1)
    pos[:, 1] = [40.0, 40.0, 5.0]
    return pos, [Cylinder(name="pole", centre_m=(0.05, 0.0), radius_m=0.2, height_m=10.0)]


def _dense_minima(rec: Recording, r: float, per_interval: int = 2000) -> np.ndarray:
    """Reference: each pair's minimum clearance (N, K) over positions interpolated densely."""
    from planner.obstacles import obstacles_from_json

    obstacles = ObstacleSet(obstacles_from_json(rec.meta["obstacles"]))
    t = np.linspace(rec.t[0], rec.t[-1], per_interval * (rec.n_samples - 1) + 1)
    pos = np.stack([np.stack([np.interp(t, rec.t, rec.pos[:, i, c]) for c in range(3)], -1)
                    for i in range(rec.n_drones)], axis=1)  # (T', N, 3)
    rel = pos[:, :, None] - obstacles.anchors(t)[:, None]
    d, _ = surface(rel, obstacles.is_cylinder, obstacles.radius_m, obstacles.height_m)
    return (d - r).min(axis=0)


def test_the_closest_clearance_between_two_samples_is_exact():
    pos, pole = _pass_by_pole()
    clear = obstacle_clearance(_recording(pos, pole), R, 2.0)
    near = clear.closest
    assert (near.drone, near.obstacle, near.name) == (0, 0, "obstacle 0 (pole)")
    assert near.clearance_m == pytest.approx(0.5 - 0.2 - R, abs=1e-9)
    assert near.t_s == pytest.approx(5.05, abs=1e-6)
    assert near.place_m == pytest.approx((0.05, 0.5, 5.0), abs=1e-6)
    assert clear.hotspots == (near,) and clear.hotspots_total == 1
    # sampled only, the closest would have been 0.05 m further away
    assert surface(pos[5, 0] - [0.05, 0, 0], True, 0.2, 10.0)[0] - R > near.clearance_m + 1e-3


def test_clearance_matches_dense_sampling_with_moving_obstacles():
    rng = np.random.default_rng(11)
    obstacles = [Cylinder(centre_m=(0.0, 0.0), radius_m=1.0, height_m=8.0, base_m=2.0),
                 Sphere(centre_m=(4.0, 4.0, 6.0), radius_m=1.5,
                        path=(Waypoint(t_s=0.0, offset_m=(0, 0, 0)),
                              Waypoint(t_s=6.0, offset_m=(-6, -2, 1)))),
                 Sphere(centre_m=(-20.0, 0.0, 5.0), radius_m=0.5)]
    pos = np.cumsum(rng.normal(0.0, 1.5, (13, 6, 3)), axis=0) + [0.0, 0.0, 6.0]
    rec = _recording(pos, obstacles, dt_s=0.5)
    clear = obstacle_clearance(rec, R, 2.0)
    dense = _dense_minima(rec, R)
    below = dense < 2.0
    close = set(zip(*np.nonzero(below), strict=True))
    assert {(h.drone, h.obstacle) for h in clear.hotspots} == close
    for h in clear.hotspots:
        assert h.clearance_m <= dense[h.drone, h.obstacle] + 1e-9
        assert h.clearance_m == pytest.approx(dense[h.drone, h.obstacle], abs=2e-3)
    assert clear.closest.clearance_m == pytest.approx(dense.min(), abs=2e-3)
    assert 3 <= clear.hotspots_total == below.sum() < dense.size, "need near and far pairs"


def test_the_closest_clearance_is_found_when_nobody_comes_near():
    pos, _ = _pass_by_pole()
    far = [Sphere(name="balloon", centre_m=(0.0, 30.0, 5.0), radius_m=1.0)]
    clear = obstacle_clearance(_recording(pos, far), R, 2.0)
    assert clear.hotspots == () and clear.hotspots_total == 0
    assert clear.closest.drone == 0
    assert clear.closest.clearance_m == pytest.approx(30.0 - 0.5 - 1.0 - R, abs=1e-9)
    assert clear.closest.t_s == pytest.approx(5.0, abs=1e-6)


def test_landed_and_crashed_drones_are_not_near_misses():
    pos, pole = _pass_by_pole()
    state = np.full((11, 2), DroneState.FLYING)
    state[:, 0] = DroneState.LANDED  # (as if parked: the same track does not count)
    assert obstacle_clearance(_recording(pos, pole, state), R, 2.0).closest.drone == 1
    state[:, :] = DroneState.CRASHED
    clear = obstacle_clearance(_recording(pos, pole, state), R, 2.0)
    assert clear.closest is None and clear.hotspots_total == 0


def test_the_report_and_its_summary_carry_the_obstacle_clearance():
    pos, pole = _pass_by_pole()
    hit = Event(EventKind.OBSTACLE_COLLISION, 5.0, (0,), {"obstacle": 0})
    report = build_report(_recording(pos, pole, events=[hit]))
    assert report.obstacles == 1 and report.obstacle_collisions == 1
    assert report.min_obstacle_clearance_m == pytest.approx(0.15, abs=1e-9)
    assert (report.min_obstacle_clearance_drone, report.min_obstacle_clearance_obstacle) == (0, 0)
    assert report.min_obstacle_clearance_t_s == pytest.approx(5.05, abs=1e-6)
    assert [h.describe() for h in report.obstacle_hotspots] == [
        "drone 0 and obstacle 0 (pole): clearance 0.15 m at t = 5.05 s"]
    assert "obstacles: 1, min clearance 0.15 m (drone 0, obstacle 0 (pole), at t = 5.05 s), " \
           "1 contact, 1 hotspot" in report.summary_lines()


def test_a_recording_without_obstacles_scores_as_before():
    pos, _ = _pass_by_pole()
    plain = build_report(_recording(pos, None))
    empty = build_report(_recording(pos, []))
    assert plain == empty
    assert (plain.obstacles, plain.obstacle_collisions, plain.min_obstacle_clearance_m,
            plain.obstacle_hotspots, plain.obstacle_hotspots_total) == (0, 0, None, [], 0)
    assert not any(line.startswith("obstacles") for line in plain.summary_lines())
    with_pole = build_report(_recording(*_pass_by_pole()))
    obstacle_fields = {name for name in type(plain).model_fields if "obstacle" in name}
    assert plain.model_dump(exclude=obstacle_fields) == \
        with_pole.model_dump(exclude=obstacle_fields)
