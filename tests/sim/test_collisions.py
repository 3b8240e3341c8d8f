"""Continuous collision detection: closed form, broad phase, ground contacts."""

from __future__ import annotations

import numpy as np
import pytest

from server.sim.collisions import ContinuousCollider, first_contact, ground_contacts

ALL = np.ones(2, dtype=bool)


def test_drones_passing_through_each_other_within_one_step_collide():
    collider = ContinuousCollider(0.15, 2)
    # they swap places within the step: at no sample are they close, yet they met
    p0 = np.array([[0.0, 0, 10], [1.0, 0, 10]])
    p1 = np.array([[1.0, 0, 10], [0.0, 0, 10]])
    pairs, frac = collider.check(p0, p1, ALL)
    assert pairs.tolist() == [[0, 1]]
    # centres 1 m apart closing at 2 m per step touch at 0.3 m: after (1 - 0.3) / 2 of the step
    assert frac[0] == pytest.approx(0.35)


def test_drones_passing_one_metre_apart_do_not_collide():
    collider = ContinuousCollider(0.15, 2)
    p0 = np.array([[-5.0, 0, 10], [5.0, 1.0, 10]])
    p1 = np.array([[5.0, 0, 10], [-5.0, 1.0, 10]])
    pairs, frac = collider.check(p0, p1, ALL)
    assert pairs.shape == (0, 2) and frac.shape == (0,)
    # ... but 0.29 m apart (closer than twice the radius) they do, halfway through the step
    p0[1, 1] = p1[1, 1] = 0.29
    pairs, frac = collider.check(p0, p1, ALL)
    assert pairs.tolist() == [[0, 1]]
    assert 0.49 < frac[0] < 0.5


def test_first_contact_matches_dense_sampling():
    rng = np.random.default_rng(5)
    d0 = rng.uniform(-1.5, 1.5, (1000, 3))
    dd = rng.uniform(-3.0, 3.0, (1000, 3))
    t = first_contact(d0, dd, 0.3)
    ts = np.linspace(0.0, 1.0, 4001)
    dist = np.linalg.norm(d0[:, None, :] + ts[None, :, None] * dd[:, None, :], axis=2)
    touching = dist <= 0.3
    hit = touching.any(axis=1)
    # every pair the dense sampling sees touching is found, and vice versa except grazes
    assert np.all(~np.isnan(t[hit]))
    graze = ~hit & ~np.isnan(t)
    assert np.all(dist[graze].min(axis=1) < 0.3 + 3e-3)
    first = ts[np.argmax(touching[hit], axis=1)]
    np.testing.assert_allclose(t[hit], first, atol=3e-4)


def _brute_force(p0, p1, alive, radius):
    n = p0.shape[0]
    i, j = np.triu_indices(n, k=1)
    keep = alive[i] & alive[j]
    i, j = i[keep], j[keep]
    d0 = p0[j] - p0[i]
    t = first_contact(d0, (p1[j] - p1[i]) - d0, 2 * radius)
    hit = ~np.isnan(t)
    return np.stack([i[hit], j[hit]], axis=1), t[hit]


def _agrees_with_brute_force(collider: ContinuousCollider, pos: np.ndarray, nxt: np.ndarray,
                             alive: np.ndarray) -> int:
    """Check one step against :func:`_brute_force` (radius 0.15 m); returns the pairs found."""
    pairs, frac = collider.check(pos, nxt, alive)
    expected, t_expected = _brute_force(pos, nxt, alive, 0.15)
    assert pairs.tolist() == expected.tolist()
    np.testing.assert_allclose(frac, t_expected)
    return len(pairs)


def test_broad_phase_equals_brute_force_over_many_steps():
    rng = np.random.default_rng(7)
    n = 300
    collider = ContinuousCollider(0.15, n, slack_m=0.3)
    pos = rng.uniform(0.0, 12.0, (n, 3))
    alive = rng.random(n) > 0.1
    total_hits = 0
    for step in range(60):
        move = rng.normal(0.0, 0.01, (n, 3))
        if step % 20 == 7:
            move[rng.integers(n, size=5)] += rng.normal(0.0, 2.0, (5, 3))  # teleports
        nxt = pos + move
        total_hits += _agrees_with_brute_force(collider, pos, nxt, alive)
        pos = nxt
    assert total_hits > 10  # the data really exercises contacts
    assert 1 < collider.rebuilds < 60  # the tree is kept between steps, and rebuilt when due


def test_adaptive_slack_equals_brute_force_on_fast_motion_sparse_and_dense():
    rng = np.random.default_rng(11)
    n = 400
    collider = ContinuousCollider(0.15, n, slack_m=0.2, max_slack_m=3.0)
    pos = rng.uniform(-40.0, 40.0, (n, 3))  # sparse: the slack grows
    alive = np.ones(n, dtype=bool)
    slacks, total_hits = [], 0
    for step in range(80):
        nxt = pos + rng.normal(0.0, 0.4, (n, 3))  # fast: up to ~1.5 m per step
        if step >= 40:  # pulled into a dense ball: the candidates pile up, the slack shrinks
            nxt *= 0.85
        total_hits += _agrees_with_brute_force(collider, pos, nxt, alive)
        slacks.append(collider.slack_now_m)
        pos = nxt
    assert total_hits > 10
    assert max(slacks[:40]) > 1.0  # grew while sparse
    assert slacks[-1] < 0.5 * max(slacks)  # and shrank once dense


def test_references_ahead_of_steady_motion_save_rebuilds_and_miss_nothing():
    rng = np.random.default_rng(4)
    n = 200
    start = rng.uniform(-15.0, 15.0, (n, 3))
    velocity = rng.normal(0.0, 0.1, (n, 3))  # metres per step, steady
    ahead, still = ContinuousCollider(0.15, n), ContinuousCollider(0.15, n)
    still.LEAD = 0.0  # references where the drones are
    alive = np.ones(n, dtype=bool)
    hits = 0
    for step in range(60):
        p0, p1 = start + step * velocity, start + (step + 1) * velocity
        expected, t_expected = _brute_force(p0, p1, alive, 0.15)
        for collider in (ahead, still):
            pairs, frac = collider.check(p0, p1, alive)
            assert pairs.tolist() == expected.tolist()
            np.testing.assert_allclose(frac, t_expected)
        hits += len(expected)
    assert hits > 0
    assert ahead.rebuilds < 0.7 * still.rebuilds  # 10 against 17


def test_candidates_that_cannot_reach_each_other_skip_the_exact_test():
    collider = ContinuousCollider(0.15, 2, slack_m=1.0)
    p = np.array([[0.0, 0, 5], [1.5, 0, 5]])  # candidates: within 0.3 + 2 m
    assert collider.check(p, p, ALL)[0].shape == (0, 2)
    assert collider._candidates.shape == (1, 2) and not collider._could_reach()
    q = p + [[0.6, 0.0, 0.0], [-0.61, 0.0, 0.0]]  # 0.29 m apart at the end: they touch
    assert collider.check(p, q, ALL)[0].tolist() == [[0, 1]]
    assert collider.rebuilds == 1


def test_a_step_that_does_not_start_where_the_last_ended_is_checked_from_its_start():
    collider = ContinuousCollider(0.15, 2)
    p = np.array([[0.0, 0, 5], [10.0, 0, 5]])
    assert collider.check(p, p, ALL)[0].shape == (0, 2)
    moved = p.copy()
    moved[1] = (0.2, 0.0, 5.0)  # put next to drone 0 between the steps (a teleport)
    pairs, frac = collider.check(moved, moved, ALL)
    assert pairs.tolist() == [[0, 1]] and frac.tolist() == [0.0]


def test_dead_drones_are_left_out_and_shapes_are_checked():
    collider = ContinuousCollider(0.15, 3)
    p = np.array([[0.0, 0, 5], [0.1, 0, 5], [0.2, 0, 5]])
    pairs, _ = collider.check(p, p, np.array([True, False, True]))
    assert pairs.tolist() == [[0, 2]]
    with pytest.raises(ValueError, match=r"\(3, 3\)"):
        collider.check(p[:2], p[:2], ALL)
    with pytest.raises(ValueError, match="radius"):
        ContinuousCollider(0.0, 3)


def test_ground_contacts_report_who_came_down_and_when():
    p0 = np.array([[0.0, 0, 1.0], [0, 0, 0.0], [0, 0, 2.0], [0, 0, 0.5]])
    p1 = np.array([[0.0, 0, -1.0], [0, 0, 0.0], [0, 0, 1.0], [0, 0, 0.0]])
    ids, frac = ground_contacts(p0, p1, np.array([True, True, True, False]))
    assert ids.tolist() == [0]  # 1 was resting, 2 is still airborne, 3 is dead
    assert frac.tolist() == [0.5]


def test_no_drones_one_drone_and_all_in_one_place():
    for n in (0, 1):
        collider = ContinuousCollider(0.15, n)
        p = np.zeros((n, 3))
        pairs, frac = collider.check(p, p, np.ones(n, dtype=bool))
        assert pairs.shape == (0, 2) and frac.shape == (0,)
    n = 30
    collider = ContinuousCollider(0.15, n)
    p = np.full((n, 3), 7.0)
    pairs, frac = collider.check(p, p + 0.01, np.ones(n, dtype=bool))
    assert pairs.tolist() == np.stack(np.triu_indices(n, k=1), axis=1).tolist()
    assert np.all(frac == 0.0)


def test_wide_spreads_equal_brute_force():
    """A show high up, wrecks on the ground far below, a drone thrown a thousand km away."""
    rng = np.random.default_rng(13)
    n = 400
    grid = np.stack(np.meshgrid(np.arange(20.0), np.arange(20.0), [0.0]), -1).reshape(-1, 3)
    pos = grid * 1.0 + [0.0, 0.0, 100.0]
    pos[:60, 2] = 0.0  # wrecks
    alive = np.ones(n, dtype=bool)
    alive[:60] = False
    alive[:5] = True  # ... and a few drones landed among them
    collider = ContinuousCollider(0.15, n)
    hits = 0
    for step in range(40):
        nxt = pos + rng.normal(0.0, 0.05, (n, 3)) * alive[:, None]
        if step == 20:
            nxt[100] = (1e6, 0.0, 50.0)
        hits += _agrees_with_brute_force(collider, pos, nxt, alive)
        pos = nxt
    assert hits > 0


def test_a_drone_at_nan_touches_nobody_and_the_others_are_still_checked():
    collider = ContinuousCollider(0.15, 3)
    p = np.array([[0.0, 0, 5], [0.2, 0, 5], [4.0, 0, 5]])
    p[2, 1] = np.nan
    for _ in range(3):
        pairs, _ = collider.check(p, p, np.ones(3, dtype=bool))
        assert pairs.tolist() == [[0, 1]]
    q = p.copy()
    q[2] = (0.1, 0.1, 5.0)  # back to a real position, next to both
    assert collider.check(q, q, np.ones(3, dtype=bool))[0].tolist() == [[0, 1], [0, 2], [1, 2]]


def test_transposed_row_views_give_the_same_answer_as_plain_arrays():
    rng = np.random.default_rng(2)
    rows0 = rng.uniform(0.0, 3.0, (3, 50))
    rows1 = rows0 + rng.normal(0.0, 0.2, (3, 50))
    alive = np.ones(50, dtype=bool)
    viewed = ContinuousCollider(0.15, 50).check(rows0.T, rows1.T, alive)
    copied = ContinuousCollider(0.15, 50).check(rows0.T.copy(), rows1.T.copy(), alive)
    assert viewed[0].tolist() == copied[0].tolist() and len(viewed[0]) > 0
    np.testing.assert_array_equal(viewed[1], copied[1])


def test_slack_stops_growing_before_grid_neighbours_become_candidates():
    """A formation on a 2 m grid flying on: growing the slack past (2 - 0.3) / 2 m would make
    every neighbour a candidate, a cost in every step; the look-ahead keeps it below."""
    grid = np.stack(np.meshgrid(np.arange(30.0), np.arange(30.0), [20.0]), -1).reshape(-1, 3)
    start = 2.0 * grid
    collider = ContinuousCollider(0.15, len(start))
    alive = np.ones(len(start), dtype=bool)
    for step in range(300):
        p0, p1 = start + [0.16 * step, 0, 0], start + [0.16 * (step + 1), 0, 0]
        assert collider.check(p0, p1, alive)[0].shape == (0, 2)
        assert collider._candidates.shape == (0, 2)
    assert 0.6 < collider.slack_now_m < 0.85
    assert collider.rebuilds < 40
