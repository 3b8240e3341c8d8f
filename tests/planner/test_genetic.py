"""genetic: the seed fitness, improvement over generations, determinism, limits."""

from __future__ import annotations

import numpy as np
import pytest

from planner.collision import pairwise_closest_approach
from planner.trajectories import genetic, ground_grid
from planner.trajectories.genetic import fitness


def _crossing():
    # two pairs meeting head-on at the same moment on straight lines
    starts = np.array([[-6.0, 0, 10], [6, 0.2, 10], [0, -6, 14], [0.2, 6, 14]])
    goals = np.array([[6.0, 0, 10], [-6, 0.2, 10], [0, 6, 14], [0.2, -6, 14]])
    return starts, goals


def test_fitness_is_the_seed_formula_on_a_hand_computed_case():
    # Two drones 0.4 m apart flying parallel 10 m legs: J = 10, one pair short by 0.6 m.
    wp = np.array([[[[0.0, 0, 0], [5, 0, 0], [10, 0, 0]],
                    [[0.0, 0.4, 0], [5, 0.4, 0], [10, 0.4, 0]]]])
    assert fitness(wp, 1.0, 100.0)[0] == pytest.approx(1.0 / (10.0 + 100.0 * 0.6**2))
    apart = wp.copy()
    apart[0, 1, :, 1] = 3.0
    assert fitness(apart, 1.0, 100.0)[0] == pytest.approx(1.0 / 10.0)


def test_population_scoring_matches_one_by_one():
    rng = np.random.default_rng(0)
    wp = rng.uniform(-3, 3, (5, 6, 3, 3))
    together = fitness(wp, 1.0, 50.0)
    alone = np.array([fitness(wp[p : p + 1], 1.0, 50.0)[0] for p in range(5)])
    np.testing.assert_allclose(together, alone)


def test_ga_improves_fitness_and_history_never_decreases():
    starts, goals = _crossing()
    result = genetic(starts, goals, assignment="given", population=30, generations=40, seed=3)
    h = result.history
    assert h.shape == (41,)
    assert np.all(np.diff(h) >= 0)
    assert h[-1] > h[0]
    assert result.fitness == pytest.approx(h[-1])
    rec = result.plan.sample(100)
    np.testing.assert_allclose(rec.pos[-1], goals, atol=1e-4)
    np.testing.assert_allclose(rec.pos[0], starts, atol=1e-4)
    # the straight-line individual collides; the evolved plan does much better
    sep = pairwise_closest_approach(rec.t, rec.pos, 1.0).min_separation_m
    assert sep > 0.5


def test_ga_is_deterministic_for_a_seed_and_differs_across_seeds():
    starts, goals = _crossing()
    a = genetic(starts, goals, assignment="given", population=12, generations=8, seed=7)
    b = genetic(starts, goals, assignment="given", population=12, generations=8, seed=7)
    c = genetic(starts, goals, assignment="given", population=12, generations=8, seed=8)
    np.testing.assert_array_equal(a.history, b.history)
    np.testing.assert_array_equal(a.plan.positions, b.plan.positions)
    assert not np.array_equal(a.offsets_m, c.offsets_m)


def test_ga_plan_respects_limits_and_zero_generations_keeps_the_initial_best():
    starts = ground_grid(9, 2.0) + [0, 0, 5]
    goals = starts + [0, 0, 4]
    result = genetic(starts, goals, population=6, generations=0, seed=1)
    assert result.history.shape == (1,)
    result.plan.check_limits()  # raises if any segment were too fast
    with pytest.raises(ValueError, match="population"):
        genetic(starts, goals, population=1)
