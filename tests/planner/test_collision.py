"""Exact continuous closest approach: against brute force, fine resampling and closed forms."""

from __future__ import annotations

import tracemalloc

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial import cKDTree

from planner.collision import (
    WINDOW_INTERVALS,
    closest_approach,
    min_separation_timeline,
    pairwise_closest_approach,
    segment_closest_approach,
)
from planner.recording import DroneState, Recording


def recording_from(t, pos, vel=None, state=None, **kw) -> Recording:
    """A Recording from positions (T, N, 3); velocity by forward differences unless given."""
    t, pos = np.asarray(t, float), np.asarray(pos, float)
    if vel is None:
        vel = np.zeros_like(pos)
        if len(t) > 1:
            vel[:-1] = np.diff(pos, axis=0) / np.diff(t)[:, None, None]
            vel[-1] = vel[-2]
    n_samples, n = pos.shape[:2]
    state = np.full((n_samples, n), DroneState.FLYING) if state is None else state
    return Recording(t=t, pos=pos, vel=vel, led=np.zeros((n_samples, n, 3)), state=state, **kw)


def brute_force(t, pos, within, alive=None, parked=None):
    """Every pair on every interval in closed form: ({(i, j): d_min < within}, global min)."""
    p = np.asarray(pos, np.float32).astype(np.float64)  # the same float32 data the scorer sees
    n_samples, n = p.shape[:2]
    if n_samples == 1:
        p = np.repeat(p, 2, axis=0)
        alive = None if alive is None else np.repeat(alive, 2, axis=0)
        parked = None if parked is None else np.repeat(parked, 2, axis=0)
    alive = np.ones(p.shape[:2], bool) if alive is None else alive
    parked = np.zeros(p.shape[:2], bool) if parked is None else parked
    close, best = {}, np.inf
    for i in range(n):
        for j in range(i + 1, n):
            d, _ = segment_closest_approach(p[:-1, i], p[1:, i], p[:-1, j], p[1:, j])
            scored = alive[:-1, i] & alive[:-1, j] & ~(parked[:-1, i] & parked[:-1, j])
            d = np.where(scored, d, np.inf)
            best = min(best, d.min())
            if d.min() < within:
                close[(i, j)] = d.min()
    return close, best


@st.composite
def random_shows(draw):
    """Small random shows: random walks of varied step scale, some drones packed together,
    irregular sample times, optionally drones that drop out (crashed), optionally drones
    parked before a take-off sample and after a touch-down sample of their own."""
    seed = draw(st.integers(0, 2 ** 32 - 1))
    rng = np.random.default_rng(seed)
    n_samples = draw(st.integers(1, 3 * WINDOW_INTERVALS + 5))
    n = draw(st.integers(2, 9))
    t = np.cumsum(rng.uniform(0.01, 0.2, n_samples))
    step = draw(st.sampled_from([0.0, 0.05, 0.5, 2.0]))
    spread = draw(st.sampled_from([0.5, 3.0, 20.0]))
    pos = rng.uniform(-spread, spread, (1, n, 3)) + np.cumsum(
        rng.normal(0, step, (n_samples, n, 3)), axis=0)
    alive = None
    if draw(st.booleans()):
        crash_at = rng.integers(0, n_samples + 1, n)
        alive = np.arange(n_samples)[:, None] < crash_at[None, :]
    parked = None
    if draw(st.booleans()):
        up, down = np.sort(rng.integers(0, n_samples + 1, (2, n)), axis=0)
        k = np.arange(n_samples)[:, None]
        parked = (k < up[None, :]) | (k >= down[None, :])
    within = draw(st.sampled_from([0.3, 1.0, 2.0, 6.0]))
    return t, pos.astype(np.float32), alive, parked, within


@settings(max_examples=150, deadline=None)
@given(random_shows())
def test_equals_brute_force_closed_form_over_all_pairs_and_intervals(show):
    t, pos, alive, parked, within = show
    got = pairwise_closest_approach(t, pos, within, alive, parked)
    close, best = brute_force(t, pos, within, alive, parked)
    assert {(int(i), int(j)) for i, j in zip(got.i, got.j, strict=True)} == set(close)
    for i, j, d in zip(got.i, got.j, got.d_min_m, strict=True):
        assert d == pytest.approx(close[(int(i), int(j))], abs=1e-9)
    assert np.all(np.diff(got.d_min_m) >= 0)
    if np.isfinite(best):
        assert got.min_separation_m == pytest.approx(best, abs=1e-9)
    else:
        assert got.min_separation_m == np.inf and got.min_pair == (-1, -1)


@settings(max_examples=40, deadline=None)
@given(random_shows())
def test_equals_fine_resampling_within_its_error_bound(show):
    t, pos, _, _, within = show
    if len(t) < 2:
        return
    got = pairwise_closest_approach(t, pos, within)
    p = pos.astype(np.float64)
    sub = 64
    frac = np.linspace(0.0, 1.0, sub + 1)
    fine = (p[:-1, None] + frac[None, :, None, None] * (p[1:] - p[:-1])[:, None])
    for i, j, d, t_hit in zip(got.i, got.j, got.d_min_m, got.t_s, strict=True):
        rel = fine[:, :, i] - fine[:, :, j]  # (intervals, sub+1, 3)
        sampled = np.linalg.norm(rel, axis=-1)
        # the true minimum lies within half a fine step of a fine sample
        rel_step = np.linalg.norm(np.diff(rel, axis=1), axis=-1).max()
        assert sampled.min() - 0.5 * rel_step - 1e-9 <= d <= sampled.min() + 1e-9
        assert t[0] <= t_hit <= t[-1]


def test_two_drones_crossing_between_samples_collide_although_samples_are_far():
    # A flies west to east, B south to north; they meet at the origin half-way through
    # the one interval, while both samples are 2*sqrt(2) m apart.
    t = [0.0, 1.0]
    pos = [[[-2, 0, 10], [0, -2, 10]], [[2, 0, 10], [0, 2, 10]]]
    got = pairwise_closest_approach(t, pos, within_m=1.0)
    assert (got.i.tolist(), got.j.tolist()) == ([0], [1])
    assert got.d_min_m[0] == pytest.approx(0.0, abs=1e-9)
    assert got.t_s[0] == pytest.approx(0.5)
    np.testing.assert_allclose(got.place_m[0], [0, 0, 10], atol=1e-9)
    sampled = min_separation_timeline(t, pos)
    np.testing.assert_allclose(sampled, [2 * np.sqrt(2)] * 2)


def test_integer_positions_over_many_samples_are_scored_as_numbers():
    # Both drones move 2 m per sample and cross between samples 4 and 5 (ints everywhere).
    k = np.arange(10)
    pos = np.zeros((10, 2, 3), dtype=int)
    pos[:, 0, 0] = 2 * k - 9
    pos[:, 1, 1] = 2 * k - 9
    got = pairwise_closest_approach(k.astype(float), pos, within_m=1.0)
    assert len(got) == 1 and got.d_min_m[0] == pytest.approx(0.0, abs=1e-9)
    assert got.t_s[0] == pytest.approx(4.5)


def test_offset_crossing_closest_approach_has_the_closed_form_value():
    # Same crossing with B 0.7 m higher: closest approach 0.7 m at t = 0.5 s.
    got = pairwise_closest_approach([0.0, 1.0], [[[-2, 0, 0], [0, -2, 0.7]],
                                                 [[2, 0, 0], [0, 2, 0.7]]], within_m=2.0)
    assert got.d_min_m[0] == pytest.approx(0.7, abs=1e-6)
    assert got.min_separation_m == pytest.approx(0.7, abs=1e-6)
    assert got.min_time_s == pytest.approx(0.5)


def test_global_minimum_is_exact_even_when_no_pair_comes_within():
    # Two drones pass 5 m apart, between samples; nothing within 2 m.
    t = np.linspace(0, 10, 11)
    x = np.linspace(-50, 50, 11)
    pos = np.zeros((11, 2, 3))
    pos[:, 0, 0] = x - 5.0  # the closest moment (x0 == x1 offset cancels) is between samples
    pos[:, 1, 0] = -(x - 5.0)
    pos[:, 1, 1] = 5.0
    got = pairwise_closest_approach(t, pos, within_m=2.0)
    assert len(got) == 0
    assert got.min_separation_m == pytest.approx(5.0, abs=1e-6)
    assert got.min_pair == (0, 1)
    assert got.min_time_s == pytest.approx(5.5, abs=1e-6)


def test_wreck_does_not_keep_making_hotspots_but_the_crash_counts():
    # Drones 0 and 1 collide at t = 1 and lie on the ground together afterwards; drone 2
    # flies over the wrecks later at 0.5 m: neither the wreck pair nor the fly-over is scored.
    t = np.arange(0, 4.01, 0.5)
    n_samples = t.size
    pos = np.zeros((n_samples, 3, 3))
    pos[:, 0, 0] = np.minimum(t, 1.0) - 1.0
    pos[:, 1, 0] = 1.0 - np.minimum(t, 1.0)
    pos[:, 2] = [0, 0, 0.5]
    pos[:4, 2, 2] = 20.0  # drone 2 arrives after the crash
    state = np.full((n_samples, 3), DroneState.FLYING)
    state[t > 1.0, :2] = DroneState.CRASHED
    got = closest_approach(recording_from(t, pos, state=state), within_m=2.0)
    assert [(int(i), int(j)) for i, j in zip(got.i, got.j, strict=True)] == [(0, 1)]
    assert got.d_min_m[0] == pytest.approx(0.0, abs=1e-9)
    assert got.t_s[0] == pytest.approx(1.0)


def test_drones_parked_side_by_side_are_not_scored_but_a_take_off_beside_them_is():
    # Drones 0 and 1 stand 0.5 m apart, motors off, the whole show; drone 2 stands 0.8 m from
    # drone 1 and takes off straight up at t = 2 s (LANDED until then).
    t = np.arange(0.0, 4.01, 0.5)
    pos = np.zeros((t.size, 3, 3))
    pos[:, 1, 0], pos[:, 2, 0] = 0.5, 1.3
    pos[:, 2, 2] = np.maximum(t - 2.0, 0.0)
    state = np.full((t.size, 3), DroneState.LANDED)
    state[t >= 2.0, 2] = DroneState.FLYING
    rec = recording_from(t, pos, state=state)
    got = closest_approach(rec, within_m=1.0)
    assert [(int(i), int(j)) for i, j in zip(got.i, got.j, strict=True)] == [(1, 2)]
    assert got.d_min_m[0] == pytest.approx(0.8)
    assert got.min_separation_m == pytest.approx(0.8) and got.min_pair == (1, 2)
    # the interval into the take-off (LANDED -> FLYING) is already scored: it starts at 1.5 s
    assert got.t_s[0] == pytest.approx(1.5)
    assert np.isinf(min_separation_timeline(t, pos, np.array([0]), None,
                                            np.ones((t.size, 3), bool))[0])


def test_only_parked_drones_have_no_scored_pair_at_all():
    t = np.arange(0.0, 2.01, 0.5)
    pos = np.zeros((t.size, 2, 3))
    pos[:, 1, 0] = 0.3
    rec = recording_from(t, pos, state=np.full((t.size, 2), DroneState.LANDED))
    got = closest_approach(rec, within_m=2.0)
    assert len(got) == 0 and got.min_separation_m == np.inf and got.min_pair == (-1, -1)


def test_single_sample_recording_scores_the_sample():
    got = pairwise_closest_approach([0.0], [[[0, 0, 0], [0.5, 0, 0], [9, 0, 0]]], 1.0)
    assert len(got) == 1 and got.d_min_m[0] == pytest.approx(0.5)
    assert got.min_separation_m == pytest.approx(0.5)


def test_one_drone_has_no_pairs():
    got = pairwise_closest_approach([0.0, 1.0], np.zeros((2, 1, 3)), 1.0)
    assert len(got) == 0 and got.min_separation_m == np.inf and got.min_pair == (-1, -1)


@pytest.mark.parametrize(("t", "pos", "within", "message"), [
    ([0.0, 1.0], np.zeros((3, 2, 3)), 1.0, "shape"),
    ([0.0, 1.0], np.zeros((2, 2, 2)), 1.0, "shape"),
    ([0.0, 1.0], np.zeros((2, 2, 3)), 0.0, "within_m"),
])
def test_bad_input_is_refused_with_a_message(t, pos, within, message):
    with pytest.raises(ValueError, match=message):
        pairwise_closest_approach(t, pos, within)


def test_many_drones_hovering_on_a_grid_match_a_kdtree_and_never_allocate_n_squared():
    # 5000 drones on a 3 m grid, jittering; one pair 0.7 m apart.  An N x N float64 matrix would
    # take 200 MB: the scan must stay far below that.
    rng = np.random.default_rng(3)
    side = 50
    g = np.stack(np.meshgrid(np.arange(side), np.arange(side), [0, 1]), -1).reshape(-1, 3) * 3.0
    g[1] = g[0] + [0.5, 0.5, 0.0]  # drone 1 moves next to drone 0
    pos = (g[None] + rng.normal(0, 0.01, (40, len(g), 3))).astype(np.float32)
    t = np.arange(40) / 25.0
    tracemalloc.start()
    got = pairwise_closest_approach(t, pos, within_m=2.0)
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    assert peak < 40 * 2 ** 20
    assert [(int(i), int(j)) for i, j in zip(got.i, got.j, strict=True)] == [(0, 1)]
    sampled = min(cKDTree(p).query(p, k=2)[0][:, 1].min() for p in pos.astype(np.float64))
    assert got.min_separation_m <= sampled + 1e-9
    assert got.min_separation_m > sampled - 0.1  # jitter of 1 cm per sample, 1/25 s apart


@settings(max_examples=30, deadline=None)
@given(random_shows())
def test_min_separation_timeline_is_the_nearest_pair_per_sample(show):
    t, pos, alive, parked, _ = show
    got = min_separation_timeline(t, pos, alive=alive, parked=parked)
    for k in range(len(t)):
        here = np.ones(pos.shape[1], bool) if alive is None else alive[k]
        p = pos[k, here].astype(np.float64)
        still = np.zeros(len(p), bool) if parked is None else parked[k, here]
        pair = np.triu_indices(len(p), 1)
        scored = ~(still[pair[0]] & still[pair[1]])
        if not scored.any():
            assert got[k] == np.inf
        else:
            expect = np.linalg.norm(p[:, None] - p[None], axis=-1)[pair][scored]
            assert got[k] == pytest.approx(expect.min(), abs=1e-9)
