"""space_time_astar: reaches the goals, respects the reservation table, keeps d_safe."""

from __future__ import annotations

import itertools
import time

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from planner.collision import pairwise_closest_approach
from planner.trajectories import ground_grid, space_time_astar
from planner.trajectories import straight_synchronized as capt
from planner.trajectories.astar import _Grid, _Reservations, _search


def _ring(n: int, spacing: float, z: float) -> np.ndarray:
    a = np.linspace(0, 2 * np.pi, n, endpoint=False)
    r = n * spacing / (2 * np.pi)
    return np.c_[r * np.cos(a), r * np.sin(a), np.full(n, z)]


def _check_plan(plan, d_safe: float = 1.0) -> None:
    rec = plan.sample(100)
    np.testing.assert_allclose(rec.pos[0], plan.starts, atol=1e-4)
    np.testing.assert_allclose(rec.pos[-1], plan.targets, atol=1e-4)
    found = pairwise_closest_approach(rec.t, rec.pos, d_safe * (1 - 1e-5))  # float32 samples
    assert len(found) == 0, f"pairs closer than d_safe: {found.i[:5]}, {found.j[:5]}"


def test_continuous_clearance_bound_holds_for_every_pair_of_moves():
    # Two drones 2 cells apart (Chebyshev) at both ends of a step, each moving <= 1 cell per
    # axis: the straight relative motion never comes closer than sqrt(2) cells.
    r = range(-4, 5)
    r0 = np.array([p for p in itertools.product(r, r, r) if max(map(abs, p)) >= 2])
    change = np.array(list(itertools.product(range(-2, 3), repeat=3)))
    worst = np.inf
    for a in r0:
        b = a + change
        b, d = b[np.abs(b).max(axis=1) >= 2], b[np.abs(b).max(axis=1) >= 2] - a
        u = np.clip(-(d @ a) / np.maximum((d * d).sum(axis=1), 1e-12), 0, 1)
        worst = min(worst, np.linalg.norm(a + u[:, None] * d, axis=1).min())
    assert worst == pytest.approx(np.sqrt(2.0))


def test_swapping_drones_get_past_each_other():
    starts = np.array([[0.0, 0, 5], [6, 0, 5]])
    goals = starts[::-1].copy()
    plan = space_time_astar(starts, goals, assignment="given", d_safe_m=1.0)
    _check_plan(plan)
    straight = capt(starts, goals, assignment="given")
    assert pairwise_closest_approach(straight.times, straight.positions.transpose(1, 0, 2),
                                     1.0).min_separation_m < 0.1


@pytest.mark.parametrize("connectivity", [6, 26])
def test_grid_to_ring_is_collision_free_and_reaches_goals(connectivity):
    starts = ground_grid(16, 2.0) + [0, 0, 5]
    goals = _ring(16, 2.0, 7.0)
    plan = space_time_astar(starts, goals, connectivity=connectivity, d_safe_m=1.0)
    _check_plan(plan)
    assert plan.meta["min_separation_m"] >= 1.0 - 1e-9
    default = space_time_astar(starts, goals, connectivity=connectivity)
    _check_plan(default, 1.64)
    assert plan.meta["connectivity"] == connectivity


def test_paths_respect_the_reservation_table():
    grid = _Grid(np.array([[0.0, 0, 5], [10, 0, 5]]), 0.7, 2)
    cube = grid.offsets(1)
    res = _Reservations(cube, len(grid.valid))
    a, b = grid.key(grid.cells_of(np.array([[0.0, 0, 5], [10.0, 0, 5]]))).tolist()
    moves = grid.moves(26)
    first = _search(grid, moves, res, a, b, 26, 1.0, 200, 100_000)
    res.add_path(first)
    second = _search(grid, moves, res, b, a, 26, 1.0, 200, 100_000)
    assert first[0] == a and first[-1] == b and second[0] == b and second[-1] == a
    for t, k in enumerate(second):
        other = first[min(t, len(first) - 1)]
        c1, c2 = np.array(grid.coords[k]), np.array(grid.coords[other])
        assert np.abs(c1 - c2).max() >= 2, f"step {t}: cells too close"
        assert res.free(t, k) or t == 0


def test_a_formation_too_dense_for_the_grid_is_spread_and_gathered_safely():
    starts = ground_grid(9, 2.0) + [0, 0, 5]
    goals = ground_grid(9, 1.2) + [0.3, 0, 9]  # 1.2 m apart: too dense for 0.71 m cells
    plan = space_time_astar(starts, goals, d_safe_m=1.0)
    assert plan.meta["spread_factors"][1] > 1.0
    _check_plan(plan, 1.0)


def test_goals_that_cannot_be_separated_are_refused_with_the_pair():
    from planner.trajectories.astar import spread_for_grid

    same = np.array([[0.0, 0, 5], [0.0, 0, 5], [4.0, 0, 5]])
    with pytest.raises(ValueError, match="goals 0 and 1 cannot be placed"):
        spread_for_grid(same, 0.7, 2, "goals")


def test_fifty_drones_plan_in_seconds():
    starts = ground_grid(50, 2.0) + [0, 0, 5]
    goals = _ring(50, 2.0, 8.0)
    t0 = time.perf_counter()
    plan = space_time_astar(starts, goals)
    elapsed = time.perf_counter() - t0
    _check_plan(plan, 1.64)
    assert elapsed < 10.0


@settings(max_examples=25, deadline=None)
@given(st.integers(2, 20), st.integers(0, 10_000))
def test_astar_on_random_permutations_keeps_d_safe_and_arrives(n, seed):
    rng = np.random.default_rng(seed)
    starts = ground_grid(n, 2.5) + [0, 0, 5]
    goals = starts[rng.permutation(n)] + [rng.uniform(-3, 3), rng.uniform(-3, 3), 2.0]
    plan = space_time_astar(starts, goals, assignment="given")
    _check_plan(plan, 1.64)
