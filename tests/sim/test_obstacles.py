"""Obstacles in the simulator: the swept contact kernel, the engine's crash and event, the
config (fixed obstacles, seeded fields), the surface query and the recording's meta."""

from __future__ import annotations

import numpy as np
import pytest

from client_api.protocol import Goto, Takeoff
from planner.obstacles import Cylinder, ObstacleSet, Sphere, Waypoint, obstacles_from_json
from planner.recording import EventKind
from server.sim.config import EngineConfig
from server.sim.engine import Engine
from server.sim.kernels.obstacles import obstacle_contacts
from server.sim.obstacle_collider import ObstacleCollider
from server.sim.obstacle_field import ObstacleField

POLE = Cylinder(name="pole", centre_m=(5.0, 0.0), radius_m=0.01, height_m=10.0)


def _dense_first_touch(p0, p1, a0, a1, obstacles: ObstacleSet, r: float, k: int,
                       samples: int = 20001) -> float:
    """Reference: the first of ``samples`` fractions of the step at which the drone is within
    ``r`` of obstacle ``k`` (plain numpy on :func:`planner.obstacles.surface`); NaN if none."""
    from planner.obstacles import surface

    t = np.linspace(0.0, 1.0, samples)[:, None]
    rel = (p0 - a0[k]) + t * ((p1 - p0) - (a1[k] - a0[k]))
    d, _ = surface(rel, obstacles.is_cylinder[k], obstacles.radius_m[k], obstacles.height_m[k])
    inside = np.flatnonzero(d <= r)
    return float(t[inside[0], 0]) if inside.size else np.nan


def test_the_kernel_matches_dense_sampling_for_random_motions():
    rng = np.random.default_rng(4)
    shapes = [Cylinder(centre_m=(0.0, 0.0), base_m=1.0, radius_m=0.4, height_m=2.0),
              Sphere(centre_m=(0.0, 0.0, 2.0), radius_m=0.7)]
    for shape in shapes:
        collider = ObstacleCollider([shape], 0.15, 400)
        obstacles = collider.set
        p0 = rng.uniform(-2.5, 2.5, (400, 3)) + [0, 0, 2]
        p1 = p0 + rng.uniform(-4.0, 4.0, (400, 3))
        a = obstacles.anchors(0.0)
        drones, hit, frac = collider.check(p0, p1, np.ones(400, bool), 0.0, 0.04)
        expected = np.array([_dense_first_touch(p0[i], p1[i], a, a, obstacles, 0.15, 0)
                             for i in range(400)])
        assert hit.tolist() == [0] * len(drones)
        assert drones.tolist() == np.flatnonzero(~np.isnan(expected)).tolist(), shape.kind
        # the dense grid's step is 5e-5; the kernel's root is exact to ~1e-15
        assert np.all(frac <= expected[drones] + 1e-12)
        assert np.all(frac > expected[drones] - 5.1e-5)
        assert 20 < len(drones) < 380, "the sample must hold both hits and misses"


def test_the_kernel_matches_dense_sampling_with_moving_obstacles_and_picks_the_first():
    rng = np.random.default_rng(9)
    obstacles = ObstacleSet([Cylinder(centre_m=(0.0, 0.0), radius_m=0.3, height_m=3.0),
                             Sphere(centre_m=(0.5, 0.5, 2.0), radius_m=0.5),
                             Cylinder(centre_m=(-0.5, 0.0), base_m=1.5, radius_m=0.2,
                                      height_m=0.5)])
    n = 300
    p0 = rng.uniform(-2.5, 2.5, (n, 3)) + [0, 0, 2]
    p1 = p0 + rng.uniform(-4.0, 4.0, (n, 3))
    a0 = obstacles.anchor_m + rng.uniform(-0.5, 0.5, (3, 3))
    a1 = a0 + rng.uniform(-2.0, 2.0, (3, 3))
    hit_d, hit_k, hit_f = np.empty(n, np.intp), np.empty(n, np.intp), np.empty(n)
    m = obstacle_contacts(np.ascontiguousarray(p0.T), np.ascontiguousarray(p1.T),
                          np.ones(n, bool), a0, a1, obstacles.is_cylinder, obstacles.radius_m,
                          obstacles.height_m, 0.15, np.empty((3, n)), np.empty(n), np.empty(n),
                          np.empty(n, np.intp), hit_d, hit_k, hit_f)
    dense = np.array([[_dense_first_touch(p0[i], p1[i], a0, a1, obstacles, 0.15, k)
                       for k in range(3)] for i in range(n)])
    touched = np.flatnonzero(~np.isnan(dense).all(axis=1))
    assert hit_d[:m].tolist() == touched.tolist()
    first = np.nanmin(dense[touched], axis=1)
    assert np.all(hit_f[:m] <= first + 1e-12) and np.all(hit_f[:m] > first - 5.1e-5)
    assert np.all(hit_f[:m] == pytest.approx(dense[touched, hit_k[:m]], abs=5.1e-5))
    assert 15 < m < n - 15 and len(set(hit_k[:m].tolist())) == 3


def test_a_moving_obstacle_sweeps_into_a_hovering_drone():
    # a balloon crossing 1 m in the step passes over the drone: caught, at the right moment
    balloon = Sphere(centre_m=(-1.0, 0.0, 5.0), radius_m=0.2,
                     path=(Waypoint(t_s=0.0, offset_m=(0.0, 0.0, 0.0)),
                           Waypoint(t_s=1.0, offset_m=(2.0, 0.0, 0.0))))
    collider = ObstacleCollider([balloon], 0.15, 1)
    here = np.array([[0.0, 0.0, 5.0]])
    drones, hit, frac = collider.check(here, here, np.ones(1, bool), 0.25, 0.75)
    assert drones.tolist() == [0] and hit.tolist() == [0]
    # the centre moves from -0.5 to +0.5 m; contact at 0.35 m before the drone: t = 0.15 / 1
    assert frac[0] == pytest.approx(0.15, abs=1e-12)
    drones, *_ = collider.check(here, here, np.ones(1, bool), 0.75, 1.0)  # gone past
    assert drones.size == 0


def test_the_earliest_obstacle_of_a_drone_is_reported_and_dead_drones_are_not():
    wall = [Cylinder(centre_m=(2.0, 0.0), radius_m=0.1, height_m=5.0),
            Cylinder(centre_m=(1.0, 0.0), radius_m=0.1, height_m=5.0)]
    collider = ObstacleCollider(wall, 0.15, 2)
    p0 = np.array([[0.0, 0.0, 1.0], [0.0, 0.0, 1.0]])
    p1 = np.array([[3.0, 0.0, 1.0], [3.0, 0.0, 1.0]])
    drones, hit, frac = collider.check(p0, p1, np.array([True, False]), 0.0, 0.04)
    assert drones.tolist() == [0] and hit.tolist() == [1]
    assert frac[0] == pytest.approx(0.75 / 3.0)


@pytest.mark.parametrize("fidelity", ["kinematic", "dynamic"])
def test_a_drone_crossing_a_thin_pole_between_two_steps_crashes(fidelity):
    engine = Engine(EngineConfig(n_drones=1, fidelity=fidelity, collision_radius_m=0.05,
                                 obstacles=(POLE,)))
    engine.submit(Takeoff(drone=0, altitude_m=3.0))
    engine.advance(3.0)
    engine.submit(Goto(drone=0, x_m=10.0, y_m=0.0, z_m=3.0, speed_mps=8.0))
    recording = engine.finish()
    hits = recording.events_of(EventKind.OBSTACLE_COLLISION)
    assert [(e.drones, e.data["obstacle"], e.data["obstacle_name"]) for e in hits] == [
        ((0,), 0, "obstacle 0 (pole)")]
    assert hits[0].data["position_m"][0] == pytest.approx(5.0 - 0.01 - 0.05, abs=1e-6)
    assert recording.crashed_ids() == [0]
    assert [e.drones for e in recording.events_of(EventKind.CRASH)] == [(0,)]
    if fidelity == "kinematic":  # at 8 m/s a 25 Hz step is 0.32 m, wider than pole and drone
        x = recording.pos[:, 0, 0]
        assert not np.any(np.abs(x - 5.0) <= 0.06), "some sample would have caught it"


def test_a_drone_flying_past_an_obstacle_is_unharmed_and_the_meta_holds_the_obstacles():
    tower = Cylinder(name="tower", centre_m=(5.0, 0.4), radius_m=0.2, height_m=10.0)
    balloon = Sphere(name="balloon", centre_m=(8.0, -5.0, 3.0), radius_m=0.5,
                     path=(Waypoint(t_s=0.0, offset_m=(0, 0, 0)),
                           Waypoint(t_s=60.0, offset_m=(0, -10, 0))))
    engine = Engine(EngineConfig(n_drones=1, fidelity="kinematic", obstacles=(tower, balloon)))
    engine.submit(Takeoff(drone=0, altitude_m=3.0))
    engine.advance(3.0)
    engine.submit(Goto(drone=0, x_m=10.0, y_m=0.0, z_m=3.0, speed_mps=4.0))
    recording = engine.finish()
    assert not recording.events_of(EventKind.OBSTACLE_COLLISION) and not recording.crashed_ids()
    assert obstacles_from_json(recording.meta["obstacles"]) == (tower, balloon)


def test_the_engine_answers_the_closest_obstacle_surface_at_a_time():
    crane = Cylinder(name="crane", centre_m=(10.0, 0.0), radius_m=1.0, height_m=20.0,
                     path=(Waypoint(t_s=0.0, offset_m=(0, 0, 0)),
                           Waypoint(t_s=10.0, offset_m=(0, 10, 0))))
    ball = Sphere(centre_m=(-10.0, 0.0, 5.0), radius_m=2.0)
    engine = Engine(EngineConfig(n_drones=1, fidelity="kinematic", obstacles=(crane, ball)))
    points = np.array([[7.0, 0.0, 5.0], [-10.0, 0.0, 10.0], [10.0, 5.0, 25.0]])
    now = engine.closest_obstacle(points)
    assert now.obstacle.tolist() == [0, 1, 0]
    assert now.distance_m == pytest.approx([2.0, 3.0, np.hypot(4.0, 5.0)])
    assert now.point_m[:2] == pytest.approx(np.array([[9.0, 0.0, 5.0], [-10.0, 0.0, 7.0]]))
    later = engine.closest_obstacle(points, t_s=5.0)  # the crane has moved 5 m north
    assert later.distance_m[2] == pytest.approx(5.0) and later.obstacle[2] == 0
    assert later.point_m[2] == pytest.approx([10.0, 5.0, 20.0])
    assert engine.obstacle_anchors(5.0)[0] == pytest.approx([10.0, 5.0, 0.0])
    inside = engine.closest_obstacle(np.array([[10.0, 0.3, 5.0]]))
    assert inside.distance_m[0] == pytest.approx(-0.7)  # 0.7 m from the side, the nearest


def test_an_obstacle_on_the_home_grid_is_refused_with_its_name():
    with pytest.raises(ValueError, match=r"obstacle 0 \(mast\) stands on the home grid.*drone 3"):
        EngineConfig(n_drones=4, obstacles=(
            Cylinder(name="mast", centre_m=(1.25, 1.25), radius_m=0.3, height_m=5.0),))


def test_an_obstacle_field_is_seeded_clear_of_the_grid_and_of_each_other():
    field = ObstacleField(seed=7, count=25, kinds=("cylinder", "sphere"),
                          area_m=((-30.0, -30.0), (30.0, 30.0)), radius_m=(0.5, 2.0))
    fixed = (Cylinder(name="tower", centre_m=(20.0, 0.0), radius_m=3.0, height_m=40.0),)
    config = EngineConfig(n_drones=100, obstacles=fixed, obstacle_field=field)
    world = config.world_obstacles
    assert world[0] == fixed[0] and len(world) == 26
    assert EngineConfig(n_drones=100, obstacles=fixed, obstacle_field=field).world_obstacles \
        == world
    other = EngineConfig(n_drones=100, obstacle_field=field.model_copy(update={"seed": 8}))
    assert other.world_obstacles != world[1:]
    copied = config.model_copy(update={"obstacle_field": other.obstacle_field, "obstacles": ()})
    assert copied.world_obstacles == other.world_obstacles  # derived, never stale
    xy = np.array([o.centre_m[:2] for o in world])
    r = np.array([o.radius_m for o in world])
    gap = np.linalg.norm(xy[:, None] - xy[None], axis=2) - (r[:, None] + r[None])
    np.fill_diagonal(gap, np.inf)
    assert gap.min() > field.min_gap_m
    assert {o.kind for o in world[1:]} == {"cylinder", "sphere"}
    assert np.all((np.abs(xy) + r[:, None] <= 30.0).all(axis=1))
    home = config.home_positions()
    assert ObstacleSet(world).nearest(home).distance_m.min() > field.min_gap_m
    assert len(EngineConfig(obstacle_field=ObstacleField(
        density_per_m2=0.01, area_m=((-50, -50), (50, 50)))).world_obstacles) == 100


def test_an_obstacle_field_that_cannot_fit_says_what_to_change():
    with pytest.raises(ValueError, match="could place only .* ask for fewer"):
        EngineConfig(obstacle_field=ObstacleField(count=50, area_m=((-8, -8), (8, 8))))
    with pytest.raises(ValueError, match="exactly one of count or density_per_m2"):
        ObstacleField()
