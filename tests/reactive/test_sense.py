"""drone.sense(): neighbours and obstacle surfaces against hand-placed drones and obstacles,
exact without noise, with the configured statistics with it; rate and cost in show time."""

from __future__ import annotations

import numpy as np
import pytest

from client_api.errors import InvalidValueError
from client_api.protocol import SensorReading
from planner.obstacles import Cylinder, Sphere
from server.sim.config import EngineConfig, SensorConfig
from server.sim.engine import Engine
from tests.reactive.conftest import EXACT, make_show


def _placed(positions, **settings) -> Engine:
    """An engine whose drones stand at ``positions`` (k, 3) in the sensors' snapshot."""
    engine = Engine(EngineConfig(n_drones=len(positions), fidelity="kinematic", **settings))
    positions = np.asarray(positions, dtype=np.float64)
    engine.fleet.place(np.arange(len(positions)), positions)
    engine.sensors.snapshot(0.0, engine.fleet.pos, engine.fleet.vel)
    return engine


def test_neighbours_within_the_radius_exactly_without_noise():
    engine = _placed([(0, 0, 2), (3, 4, 2), (0, 0, 9), (20, 0, 2)], sensor=EXACT)
    reading = engine.sense([0], 8.0)[0]
    seen = {n.id: n for n in reading.neighbours}
    assert sorted(seen) == [1, 2]  # 5 m and 7 m away; drone 3 is 20 m away
    assert seen[1].position_m == (3.0, 4.0, 0.0) and seen[1].distance_m == 5.0
    assert seen[2].position_m == (0.0, 0.0, 7.0) and seen[2].velocity_mps == (0.0, 0.0, 0.0)
    assert [n.id for n in engine.sense([0], 5.5)[0].neighbours] == [1]
    assert engine.sense([3])[0].neighbours == []  # the default range is 10 m


def test_the_nearest_obstacle_surface_within_the_radius():
    tower = Cylinder(centre_m=(6.0, 0.0), radius_m=1.0, height_m=10.0)
    ball = Sphere(centre_m=(0.0, -20.0, 5.0), radius_m=2.0)
    engine = _placed([(-1, 0, 0)], sensor=EXACT, obstacles=(tower, ball))
    engine.fleet.place(np.array([0]), np.array([[0.0, 0.0, 3.0]]))
    engine.sensors.snapshot(0.0, engine.fleet.pos, engine.fleet.vel)
    (seen,) = engine.sense([0], 8.0)[0].obstacles
    assert seen.obstacle == 0 and seen.distance_m == pytest.approx(5.0)
    assert seen.point_m == pytest.approx((5.0, 0.0, 0.0))  # relative to the drone
    assert engine.sense([0], 4.0)[0].obstacles == []  # out of range


def test_noise_has_the_configured_spread_and_a_snapshot_reads_the_same_twice():
    sensor = SensorConfig(position_noise_m=0.2, velocity_noise_mps=0.1, distance_noise_m=0.0)
    engine = _placed([(0, 0, 0), (2, 0, 0)], sensor=sensor)
    first = engine.sense([0])[0]
    assert first == engine.sense([0])[0]  # the same snapshot: the same numbers
    errors, vel_errors = [], []
    for _ in range(2000):
        engine.sensors.snapshot(engine.sensors.next_s, engine.fleet.pos, engine.fleet.vel)
        (n,) = engine.sense([0])[0].neighbours
        errors.append(np.subtract(n.position_m, (2.0, 0.0, 0.0)))
        vel_errors.append(n.velocity_mps)
    errors, vel_errors = np.array(errors), np.array(vel_errors)
    assert np.abs(errors.mean(axis=0)).max() < 0.02  # unbiased (4 sigma of the mean)
    assert errors.std(axis=0) == pytest.approx([0.2] * 3, rel=0.08)
    assert vel_errors.std(axis=0) == pytest.approx([0.1] * 3, rel=0.08)
    assert abs(np.corrcoef(errors[:, 0], errors[:, 1])[0, 1]) < 0.1  # axes independent


def test_a_reading_is_at_most_one_sensor_period_old_and_costs_no_show_time(transport_kind):
    show = make_show(transport_kind, n_drones=2, fidelity="kinematic", physics_rate_hz=100.0,
                     sensor=SensorConfig(rate_hz=10.0))
    drone = show.connect(0)
    drone.takeoff(2.0)
    for _ in range(15):
        before = show.time_s
        reading = drone.sense()
        assert show.time_s == before
        assert 0.0 <= reading.age_s <= 0.1 + 1e-9
        assert reading.sampled_at_s == pytest.approx(round(reading.sampled_at_s / 0.1) * 0.1)
        show.sleep(0.03)


@pytest.mark.parametrize("radius", [0, -1.0, float("nan"), "far", True])
def test_a_bad_radius_is_refused(transport_kind, radius):
    show = make_show(transport_kind, n_drones=1)
    with pytest.raises(InvalidValueError, match="radius"):
        show.connect(0).sense(radius)


def test_a_reading_carries_its_neighbours_as_columns_and_builds_records_only_when_read():
    grid = [(x, y, 2.0) for x in range(0, 15, 3) for y in range(0, 15, 3)]  # 25 drones 3 m apart
    engine = _placed(grid, sensor=EXACT)
    readings = engine.sense(np.arange(len(grid)))
    assert all("neighbours" not in r.__dict__ for r in readings)  # nothing built per neighbour
    r = readings[12]  # the middle drone: 12 others within 10 m
    ids, pos, vel, dist = r.arrays()
    assert pos.shape == (len(ids), 3) == vel.shape and dist.shape == ids.shape
    expected = np.array(grid)[ids] - np.array(grid[12])
    np.testing.assert_allclose(pos, expected)
    np.testing.assert_allclose(dist, np.linalg.norm(expected, axis=1))
    assert [n.id for n in r.neighbours] == ids.tolist()
    assert [n.position_m for n in r.neighbours] == [tuple(p) for p in expected.tolist()]
    wire = r.model_dump_json()
    assert '"neighbour_ids"' in wire and '"id"' not in wire  # columns, not one object each
    back = SensorReading.model_validate_json(wire)
    assert back == r and back.neighbours == r.neighbours


def test_a_reading_whose_columns_disagree_is_refused():
    with pytest.raises(ValueError, match="2 neighbours needs 6 position"):
        SensorReading(drone=0, sampled_at_s=0.0, age_s=0.0, radius_m=10.0, neighbour_ids=[1, 2],
                      neighbour_positions_m=[1.0, 2.0, 3.0], neighbour_velocities_mps=[0.0] * 6,
                      neighbour_distances_m=[3.7, 1.0], obstacles=[])


def test_the_noise_of_scalar_keys_hashed_as_ints_is_the_noise_of_array_keys():
    from server.sim.sensing import gaussian

    me, other, axis = np.arange(7)[:, None], np.arange(7)[None, :, None], np.arange(3)
    fast = gaussian(11, 2, 40, me, other, axis)  # salt and snapshot index: Python ints
    slow = gaussian(11, np.array([2]), np.array([40]), me, other, axis)  # all element-wise
    np.testing.assert_array_equal(fast, slow)
