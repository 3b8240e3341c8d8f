"""CAPT (straight_synchronized): the separation guarantee, the limits and the timing."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
from scipy.spatial.distance import pdist

from planner.collision import pairwise_closest_approach
from planner.limits import DroneLimits
from planner.trajectories import straight_synchronized
from planner.trajectories.timing import peak_rates


def _point_sets(n: int):
    coords = st.floats(-15.0, 15.0, allow_nan=False, allow_infinity=False, width=32)
    return arrays(np.float64, (n, 3), elements=coords)


@st.composite
def start_goal_sets(draw):
    n = draw(st.integers(2, 9))
    starts, goals = draw(_point_sets(n)), draw(_point_sets(n))
    return starts, goals


def _fine_min_separation(plan, rate_hz: float = 400.0) -> float:
    """Minimum pairwise distance over a fine sampling of the plan (vectorized, brute force)."""
    rec = plan.sample(rate_hz)
    pos = rec.pos.astype(np.float64)
    return float(min(pdist(frame).min() for frame in pos))


@settings(max_examples=60, deadline=None)
@given(start_goal_sets())
def test_capt_keeps_the_theorem_3_3_clearance(sets):
    starts, goals = sets
    spacing = min(pdist(starts).min(), pdist(goals).min())
    plan = straight_synchronized(starts, goals)
    rec = plan.sample(50)
    found = pairwise_closest_approach(rec.t, rec.pos, within_m=max(spacing, 1e-3))
    # Starts and goals separated by more than 2*sqrt(2)*R  =>  pairs never closer than 2R.
    two_r = spacing / np.sqrt(2.0)
    assert found.min_separation_m >= two_r * (1 - 1e-4) - 1e-5


def test_capt_clearance_on_a_dense_swap_is_measured_independently():
    # Two rows trading places: straight lines through each other unless the assignment is CAPT's.
    starts = np.array([[x, 0.0, 10.0] for x in range(0, 10, 2)], dtype=float)
    goals = starts[::-1] + [0.0, 3.0, 0.0]
    plan = straight_synchronized(starts, goals)
    assert _fine_min_separation(plan) >= 2.0 / np.sqrt(2.0) - 1e-6
    assert plan.meta["guaranteed_clearance_m"] == pytest.approx(2.0 / np.sqrt(2.0))


def test_given_assignment_of_crossing_drones_collides_but_capt_does_not():
    starts = np.array([[0.0, 0.0, 10.0], [10.0, 0.0, 10.0]])
    goals = np.array([[10.0, 0.0, 10.0], [0.0, 0.0, 10.0]])
    crossing = straight_synchronized(starts, goals, assignment="given")
    assert _fine_min_separation(crossing) < 0.1
    capt = straight_synchronized(starts, goals)
    assert capt.duration_s < 1e-9 or _fine_min_separation(capt) >= 10.0 - 1e-6


@pytest.mark.parametrize("scaling", ["min_jerk", "septic"])
def test_capt_is_as_fast_as_the_limits_allow_and_no_faster(scaling):
    limits = DroneLimits()
    rng = np.random.default_rng(3)
    starts = rng.uniform(-20, 20, (12, 3)) + [0, 0, 30]
    goals = rng.uniform(-20, 20, (12, 3)) + [0, 0, 30]
    plan = straight_synchronized(starts, goals, limits, scaling=scaling)
    rec = plan.sample(1000)
    vel = rec.vel.astype(np.float64)
    acc = np.diff(vel, axis=0) / np.diff(rec.t)[:, None, None]
    h = np.hypot(vel[..., 0], vel[..., 1]).max()
    assert h <= limits.max_speed_horizontal_mps * (1 + 1e-4)
    assert vel[..., 2].max() <= limits.max_speed_up_mps * (1 + 1e-4)
    assert -vel[..., 2].min() <= limits.max_speed_down_mps * (1 + 1e-4)
    assert np.linalg.norm(acc, axis=2).max() <= limits.max_accel_mps2 * (1 + 1e-3)
    # Tight: some drone reaches one of its limits (the duration is the shortest allowed).
    ph, pv, pa = peak_rates(plan.ends - plan.starts, plan.duration_s, scaling)
    ratios = np.concatenate([ph / limits.max_speed_horizontal_mps,
                             np.maximum(pv, 0) / limits.max_speed_up_mps,
                             np.maximum(-pv, 0) / limits.max_speed_down_mps,
                             pa / limits.max_accel_mps2])
    assert ratios.max() == pytest.approx(1.0)


def test_capt_starts_together_arrives_together_on_straight_lines():
    rng = np.random.default_rng(5)
    starts = rng.uniform(-10, 10, (8, 3)) + [0, 0, 20]
    goals = rng.uniform(-10, 10, (8, 3)) + [0, 0, 20]
    plan = straight_synchronized(starts, goals)
    rec = plan.sample(25)
    np.testing.assert_allclose(rec.pos[0], starts, atol=1e-5)
    np.testing.assert_allclose(rec.pos[-1], plan.targets, atol=1e-4)
    assert sorted(plan.meta["goal_of"]) == list(range(8))
    # every sample lies on the drone's line from start to target
    d = plan.targets - starts
    rel = rec.pos.astype(np.float64) - starts[None]
    cross = np.cross(rel, d[None])
    assert np.abs(cross).max() < 1e-3
    # everybody moves at every interior sample (synchronized)
    assert np.all(np.linalg.norm(rec.vel[1:-1], axis=2) > 0)


def test_fewer_goals_than_drones_leaves_the_rest_holding():
    starts = np.array([[0.0, 0, 10], [4.0, 0, 10], [8.0, 0, 10]])
    goals = np.array([[0.0, 5, 10], [4.0, 5, 10]])
    plan = straight_synchronized(starts, goals)
    holding = [i for i, g in enumerate(plan.meta["goal_of"]) if g < 0]
    assert len(holding) == 1
    np.testing.assert_allclose(plan.ends[holding[0]], starts[holding[0]])
