"""Assignment: optimal against brute force on small cases, unequal counts, the sparse solver
equal to the dense one, greedy equal to the textbook greedy."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from scipy.spatial.distance import cdist

from planner import assignment as asg


def brute(starts, goals):
    """(best sum of squares, best max distance, best sum among max-optimal) over all
    injective drone -> goal maps."""
    d = cdist(starts, goals)
    m = len(goals)
    best_sq, best_max, tie_sq = np.inf, np.inf, np.inf
    for drones in itertools.permutations(range(len(starts)), m):
        dist = d[list(drones), range(m)]
        sq, mx = float(np.sum(dist**2)), float(dist.max())
        best_sq = min(best_sq, sq)
        if mx < best_max - 1e-12:
            best_max, tie_sq = mx, sq
        elif abs(mx - best_max) <= 1e-12:
            tie_sq = min(tie_sq, sq)
    return best_sq, best_max, tie_sq


def textbook_greedy(starts, goals):
    d = cdist(starts, goals)
    taken_s, taken_g, goal_of = set(), set(), {}
    for flat in np.argsort(d, axis=None, kind="stable"):
        i, j = divmod(int(flat), len(goals))
        if i not in taken_s and j not in taken_g:
            taken_s.add(i)
            taken_g.add(j)
            goal_of[i] = j
    return goal_of


CASES = [(n, m, seed) for n, m in ((3, 3), (5, 5), (7, 7), (6, 4), (7, 3)) for seed in range(4)]


@pytest.mark.parametrize("n,m,seed", CASES)
def test_min_sum_squares_and_bottleneck_are_optimal(n, m, seed):
    rng = np.random.default_rng(seed)
    s, g = rng.uniform(0, 10, (n, 3)), rng.uniform(0, 10, (m, 3))
    best_sq, best_max, tie_sq = brute(s, g)
    for a in (asg.min_sum_squares(s, g), asg.min_sum_squares(s, g, dense_limit=0)):
        assert a.cost_sum_squares == pytest.approx(best_sq, rel=1e-9) and a.exact
    b = asg.bottleneck(s, g)
    assert b.max_distance_m == pytest.approx(best_max, rel=1e-9) and b.exact is True
    assert b.cost_sum_squares == pytest.approx(tie_sq, rel=1e-9)


@pytest.mark.parametrize("n,m,seed", CASES)
def test_greedy_is_the_textbook_greedy(n, m, seed):
    rng = np.random.default_rng(100 + seed)
    s, g = rng.uniform(0, 10, (n, 3)), rng.uniform(0, 10, (m, 3))
    a = asg.greedy(s, g)
    assert {i: int(j) for i, j in enumerate(a.goal_of) if j >= 0} == textbook_greedy(s, g)


def test_greedy_matches_textbook_on_a_larger_set():
    rng = np.random.default_rng(7)
    s, g = rng.uniform(0, 30, (250, 3)), rng.uniform(0, 30, (180, 3))
    a = asg.greedy(s, g)
    assert {i: int(j) for i, j in enumerate(a.goal_of) if j >= 0} == textbook_greedy(s, g)


def test_assignment_is_a_valid_matching_with_consistent_summary():
    rng = np.random.default_rng(1)
    s, g = rng.uniform(0, 50, (40, 3)), rng.uniform(0, 50, (25, 3))
    for method in asg.METHODS:
        a = asg.assign(s, g, method)
        assigned = a.goal_of[a.goal_of >= 0]
        assert sorted(assigned.tolist()) == list(range(25))  # every goal exactly once
        assert len(a.unassigned) == 15 and np.all(a.goal_of[a.unassigned] == -1)
        assert np.all(np.isnan(a.distance_m[a.unassigned]))
        assert a.max_distance_m == pytest.approx(np.nanmax(a.distance_m))
        assert a.cost_sum_squares == pytest.approx(np.nansum(a.distance_m**2))
        inv = a.drone_of(25)
        assert np.all(a.goal_of[inv] == np.arange(25))


def test_extra_drones_hold_or_land_as_the_caller_chooses():
    s = np.array([[0.0, 0, 10], [100, 0, 10], [1, 0, 10]])
    g = np.array([[0.0, 0, 20], [1, 0, 20]])
    hold = asg.min_sum_squares(s, g, extra="hold")
    land = asg.min_sum_squares(s, g, extra="land")
    assert hold.unassigned.tolist() == [1] and hold.extra == "hold" and land.extra == "land"
    assert hold.targets(s, g)[1].tolist() == [100, 0, 10]
    assert land.targets(s, g, ground_z_m=0.0)[1].tolist() == [100, 0, 0]
    assert np.allclose(hold.targets(s, g)[[0, 2]], g)
    with pytest.raises(ValueError, match="extra must be one of"):
        asg.greedy(s, g, extra="fly away")


def test_fewer_drones_than_goals_and_bad_input_are_errors():
    with pytest.raises(ValueError, match="3 goals but only 2 drones"):
        asg.min_sum_squares(np.zeros((2, 3)), np.ones((3, 3)))
    with pytest.raises(ValueError, match="shape"):
        asg.bottleneck(np.zeros((2, 2)), np.zeros((2, 2)))
    with pytest.raises(ValueError, match="finite"):
        asg.greedy(np.full((2, 3), np.nan), np.zeros((2, 3)))
    with pytest.raises(ValueError, match="method must be one of"):
        asg.assign(np.zeros((1, 3)), np.zeros((1, 3)), "random")


def _ground_to_sky(n, m, seed):
    rng = np.random.default_rng(seed)
    side = int(np.ceil(np.sqrt(n)))
    k = rng.permutation(n)
    s = np.column_stack([k % side * 2.0, k // side * 2.0, np.zeros(n)])
    g = rng.uniform(-20, 20, (m, 3)) * [1, 0.3, 1] + [side, 0, 50]
    return s, g


@pytest.mark.parametrize("n,m", [(400, 400), (400, 300)])
def test_sparse_solver_equals_dense_hungarian(n, m):
    s, g = _ground_to_sky(n, m, seed=n + m)
    dense = asg.min_sum_squares(s, g)
    sparse = asg.min_sum_squares(s, g, dense_limit=0)
    assert sparse.exact
    assert sparse.cost_sum_squares == pytest.approx(dense.cost_sum_squares, rel=1e-9)


def test_bottleneck_shortens_the_longest_flight_versus_min_sum_squares():
    s, g = _ground_to_sky(300, 300, seed=5)
    mss, bot, gre = asg.min_sum_squares(s, g), asg.bottleneck(s, g), asg.greedy(s, g)
    assert bot.exact and bot.max_distance_m <= mss.max_distance_m + 1e-9
    assert mss.cost_sum_squares <= bot.cost_sum_squares + 1e-6
    assert mss.cost_sum_squares <= gre.cost_sum_squares + 1e-6
    # no assignment can beat the nearest-drone bound on the longest flight
    assert bot.max_distance_m >= cdist(g, s).min(axis=1).max() - 1e-9


def _assert_full_matching(a, m):
    assigned = a.goal_of[a.goal_of >= 0]
    assert sorted(assigned.tolist()) == list(range(m))  # every goal exactly once


@pytest.mark.parametrize("n,m,seed", [(30, 30, 0), (60, 60, 1), (200, 200, 2), (400, 400, 3)])
def test_auction_is_within_its_bound_of_the_hungarian_optimum(n, m, seed):
    s, g = _ground_to_sky(n, m, seed)
    opt = asg.min_sum_squares(s, g).cost_sum_squares
    eps = 1e-3
    a = asg.auction(s, g, eps_final=eps)
    _assert_full_matching(a, m)
    assert opt - 1e-6 <= a.cost_sum_squares <= opt + m * eps  # the eps-CS guarantee
    assert a.cost_sum_squares - opt <= a.optimality_gap_m2 + 1e-6  # the certificate holds
    assert a.optimality_gap_m2 <= m * eps + 1e-6


def test_auction_finds_the_optimum_on_well_separated_pairs():
    rng = np.random.default_rng(4)
    s = rng.uniform(0, 1000, (150, 3))
    g = s[rng.permutation(150)] + rng.uniform(-0.5, 0.5, (150, 3))
    a = asg.auction(s, g)
    assert a.cost_sum_squares == pytest.approx(asg.min_sum_squares(s, g).cost_sum_squares,
                                               rel=1e-12)
    assert a.exact and a.method == "auction"


@pytest.mark.parametrize("n,m", [(80, 50), (300, 120)])
def test_auction_with_more_drones_than_goals(n, m):
    s, g = _ground_to_sky(n, m, seed=n)
    a = asg.auction(s, g, extra="land", eps_final=1e-3)
    _assert_full_matching(a, m)
    assert len(a.unassigned) == n - m and a.extra == "land"
    opt = asg.min_sum_squares(s, g).cost_sum_squares
    assert opt - 1e-6 <= a.cost_sum_squares <= opt + a.optimality_gap_m2 + 1e-6


def test_auction_is_deterministic_and_checks_eps():
    s, g = _ground_to_sky(200, 200, seed=9)
    first, second = asg.auction(s, g), asg.auction(s, g)
    assert np.array_equal(first.goal_of, second.goal_of)
    with pytest.raises(ValueError, match="eps_final"):
        asg.auction(s, g, eps_final=0.0)


def test_min_sum_squares_switches_to_the_auction_only_when_asked_or_large():
    s, g = _ground_to_sky(100, 100, seed=3)
    assert asg.min_sum_squares(s, g).optimality_gap_m2 == 0.0
    fast = asg.min_sum_squares(s, g, exact=False)
    assert fast.method == "min_sum_squares" and fast.optimality_gap_m2 is not None
    assert fast.cost_sum_squares <= asg.min_sum_squares(s, g).cost_sum_squares + \
        fast.optimality_gap_m2 + 1e-6
