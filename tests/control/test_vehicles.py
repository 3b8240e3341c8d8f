"""The two vehicle models hold their limits, vectorized over K worlds × N vehicles."""

import numpy as np
import pytest

from control.fixed_wing import FixedWing
from control.point_mass import PointMass


def test_fixed_wing_holds_speed_and_turn_rate_limits():
    fw = FixedWing(v_min=8.0, v_max=16.0, turn_rate_max=0.5)
    rng = np.random.default_rng(0)
    v = fw.initial_velocity(rng.uniform(-np.pi, np.pi, (6, 5)), 12.0)
    x = np.zeros_like(v)
    for _ in range(50):
        h0 = np.arctan2(v[..., 1], v[..., 0])
        x, v = fw.step(x, v, rng.normal(0, 50.0, v.shape), 0.1)
        s = np.linalg.norm(v, axis=-1)
        assert np.all((s >= 8.0 - 1e-9) & (s <= 16.0 + 1e-9))
        turn = np.abs((np.arctan2(v[..., 1], v[..., 0]) - h0 + np.pi) % (2 * np.pi) - np.pi)
        assert np.all(turn <= 0.5 * 0.1 + 1e-9)


def test_fixed_wing_cannot_hover():
    fw = FixedWing()
    v = fw.initial_velocity(np.zeros(1), 12.0)
    _, v = fw.step(np.zeros((1, 2)), v, -0.099 * v, 10.0)    # ask for 1 % of v, for 10 s
    assert np.linalg.norm(v) == pytest.approx(fw.v_min)
    with pytest.raises(ValueError, match="0 < v_min"):
        FixedWing(v_min=0.0)


def test_point_mass_limits_acceleration_and_speed_and_may_hover():
    pm = PointMass(v_max=10.0, accel_max=2.0)
    x, v = pm.step(np.zeros((2, 3)), np.zeros((2, 3)), np.array([[100.0, 0, 0], [0, 0, 0]]), 1.0)
    np.testing.assert_allclose(v, [[2.0, 0, 0], [0, 0, 0]])
    for _ in range(20):
        x, v = pm.step(x, v, np.array([[100.0, 0, 0], [0, 0, 0]]), 1.0)
    np.testing.assert_allclose(np.linalg.norm(v, axis=-1), [10.0, 0.0])


def test_a_fixed_wing_asked_to_reverse_slows_down_while_it_turns():
    """v* behind the aircraft: it brakes (the part of v* along its heading is negative),
    never speeds up to turn on a wider circle."""
    fw = FixedWing(v_min=8.0, v_max=16.0, accel_max=4.0)
    v = fw.initial_velocity(np.zeros(1), 12.0)
    _, v = fw.step(np.zeros((1, 2)), v, np.array([[-1e3, 1.0]]), 0.5)
    assert np.linalg.norm(v) == pytest.approx(12.0 - 4.0 * 0.5)
