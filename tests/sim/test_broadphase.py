"""The broad-phase kernels against plain numpy: cell list, stray test, candidate filter."""

from __future__ import annotations

import numpy as np
import pytest

from server.sim.collisions import first_contact
from server.sim.kernels import broadphase as bp


def _brute_pairs(points: np.ndarray, radius: float) -> np.ndarray:
    """All pairs (k,2), i < j, sorted, of points (3,N) with dx*dx + dy*dy + dz*dz <= r^2."""
    i, j = np.triu_indices(points.shape[1], k=1)
    with np.errstate(over="ignore", invalid="ignore"):  # the far outliers
        d = points[:, j] - points[:, i]
        keep = d[0] * d[0] + d[1] * d[1] + d[2] * d[2] <= radius * radius
    return np.stack([i[keep], j[keep]], axis=1)


def _sorted(pairs: np.ndarray) -> np.ndarray:
    return pairs[np.lexsort((pairs[:, 1], pairs[:, 0]))]


def _rows(points: np.ndarray) -> np.ndarray:
    return np.ascontiguousarray(points.T)


def _clouds() -> dict[str, np.ndarray]:
    rng = np.random.default_rng(3)
    grid = np.stack(np.meshgrid(np.arange(20.0), np.arange(20.0), [10.0]), -1).reshape(-1, 3)
    centres = rng.uniform(-50.0, 50.0, (6, 3))
    return {
        "uniform": rng.uniform(-10.0, 10.0, (800, 3)),
        "clustered": (centres[rng.integers(6, size=600)] + rng.normal(0.0, 0.7, (600, 3))),
        "one cell": rng.uniform(0.0, 0.05, (150, 3)),
        "grid at the radius": 2.0 * grid,  # neighbours exactly 2 m apart: within, inclusive
        "show with wrecks below": np.concatenate(
            [grid * 3.0 + [0.0, 0.0, 90.0], rng.uniform(0.0, 60.0, (40, 3)) * [1, 1, 0]]),
        "far outliers": np.concatenate([rng.uniform(0.0, 5.0, (300, 3)),
                                        [[1e6, 0, 0], [1e6 + 1.0, 0, 0], [-3e12, 5, 5],
                                         [-3e12, 5.5, 5], [1e300, 0, 0], [-1e300, 0, 0]]]),
        "offset far from the origin": rng.uniform(0.0, 30.0, (500, 3)) + 1e5,
    }


@pytest.mark.parametrize("name", list(_clouds()))
@pytest.mark.parametrize("radius", [0.3, 1.3, 2.0, 4.5])
def test_cell_list_finds_exactly_the_brute_force_pairs(name, radius):
    points = _rows(_clouds()[name])
    pairs = bp.pairs_within(points, radius)
    assert pairs.dtype == np.intp and pairs.shape[1] == 2
    assert np.all(pairs[:, 0] < pairs[:, 1])
    np.testing.assert_array_equal(_sorted(pairs), _brute_pairs(points, radius))


def test_cell_list_counts_the_pairs_within_an_outer_radius():
    points = _rows(_clouds()["clustered"])
    pairs, n_outer = bp.pairs_within_counting(points, 1.0, 1.6)
    np.testing.assert_array_equal(_sorted(pairs), _brute_pairs(points, 1.0))
    assert n_outer == len(_brute_pairs(points, 1.6))
    # an outer radius below the radius counts the radius's pairs
    assert bp.pairs_within_counting(points, 1.0, 0.5)[1] == len(pairs)


def test_cell_list_degenerate_inputs():
    empty = np.empty((3, 0))
    for n in (0, 1):
        assert bp.pairs_within(np.zeros((3, n)), 1.0).shape == (0, 2)
    assert bp.pairs_within(empty, 1.0).shape == (0, 2)
    two = _rows(np.array([[0.0, 0, 0], [0.5, 0, 0]]))
    assert bp.pairs_within(two, 0.5).tolist() == [[0, 1]]  # inclusive
    assert bp.pairs_within(two, 0.4999).shape == (0, 2)
    same = np.zeros((3, 40))  # all at one point: every pair, even at radius 0
    assert len(bp.pairs_within(same, 0.0)) == 40 * 39 // 2
    # a negative or NaN radius finds nothing; an infinite one every finite pair
    assert bp.pairs_within(same, -1.0).shape == (0, 2)
    assert bp.pairs_within(same, np.nan).shape == (0, 2)
    spread = _rows(_clouds()["far outliers"])
    assert len(bp.pairs_within(spread, np.inf)) == spread.shape[1] * (spread.shape[1] - 1) // 2
    # points with a non-finite coordinate have no pairs; the others are unaffected
    holes = _rows(_clouds()["uniform"][:200])
    holes[0, 5], holes[1, 7], holes[2, 9] = np.nan, np.inf, -np.inf
    expected = _brute_pairs(holes, 2.0)  # NaN/inf distances compare false already
    np.testing.assert_array_equal(_sorted(bp.pairs_within(holes, 2.0)), expected)
    assert not np.isin(expected, [5, 7, 9]).any()


def test_cell_list_is_the_same_run_to_run():
    points = _rows(_clouds()["clustered"])
    np.testing.assert_array_equal(bp.pairs_within(points, 1.2), bp.pairs_within(points, 1.2))


def test_far_from_reference_matches_numpy_and_maps_nan_to_inf():
    rng = np.random.default_rng(8)
    n = 1001
    p0, ref = rng.normal(0.0, 5.0, (3, n)), rng.normal(0.0, 5.0, (3, n))
    p1 = p0 + rng.normal(0.0, 0.3, (3, n))
    far2 = np.empty(n)
    worst = bp.far_from_reference(p0, p1, ref, far2)
    expected = np.maximum(((p0 - ref) ** 2).sum(axis=0), ((p1 - ref) ** 2).sum(axis=0))
    np.testing.assert_allclose(far2, expected, rtol=1e-15)
    assert worst == far2.max()
    p1[1, 17] = np.nan
    assert bp.far_from_reference(p0, p1, ref, far2) == np.inf and far2[17] == np.inf
    assert bp.far_from_reference(np.empty((3, 0)), np.empty((3, 0)), np.empty((3, 0)),
                                 np.empty(0)) == 0.0


def test_references_lead_the_motion_and_the_slack_covers_the_longest_step():
    p0 = np.zeros((3, 3))
    p1 = np.array([[2.0, 0.5, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]])
    ref = np.empty((3, 3))
    assert bp.place_references(p0, p1, 0.5, 0.9, ref) == 2.0  # the longest step, 2 m
    np.testing.assert_allclose(ref[0], [1.8, 0.45, 0.0])  # the fastest by 0.9 of the slack
    assert bp.place_references(p0, p1, 4.0, 0.0, ref) == 4.0
    np.testing.assert_array_equal(ref, p0)
    p1[2, 1] = np.nan  # a step with a NaN is ignored for the slack
    assert bp.place_references(p0, p1, 0.5, 0.9, ref) == 2.0


def _random_steps(rng, n):
    p0 = rng.uniform(-2.0, 2.0, (3, n))
    p1 = p0 + rng.normal(0.0, 0.6, (3, n))
    p0[:, :40] = p1[:, :40] = 0.0  # some pairs touching throughout: fraction 0
    return p0, p1


def test_touching_fractions_are_bit_identical_to_first_contact():
    rng = np.random.default_rng(21)
    n = 300
    p0, p1 = _random_steps(rng, n)
    pairs = np.stack(np.triu_indices(n, k=1), axis=1)
    far2 = np.full(n, np.inf)  # nobody filtered out
    hits, frac = bp.touching(pairs, np.zeros(len(pairs)), far2, 0.0, np.ones(n, dtype=bool),
                             p0, p1, 0.3)
    i, j = pairs[:, 0], pairs[:, 1]
    d0 = p0.T[j] - p0.T[i]
    t = first_contact(d0, (p1.T[j] - p1.T[i]) - d0, 0.3)
    hit = ~np.isnan(t)
    assert hit.sum() > 100 and (t[hit] > 0).sum() > 100  # more than the first buffer holds
    np.testing.assert_array_equal(hits, pairs[hit])  # in the candidates' order
    np.testing.assert_array_equal(frac, t[hit])  # bit for bit


def test_touching_skips_candidates_that_cannot_reach_and_dead_drones():
    p0 = np.array([[0.0, 0.29, 5.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]])  # 0 and 1 touch
    pairs = np.array([[0, 1], [0, 2]])
    alive = np.ones(3, dtype=bool)
    far2 = np.zeros(3)
    gaps = np.array([-0.01, 4.7])
    hits, frac = bp.touching(pairs, gaps, far2, 1e-9, alive, p0, p0, 0.3)
    assert hits.tolist() == [[0, 1]] and frac.tolist() == [0.0]
    # the filter trusts the gaps: told the pair was 1 m apart at the reference with neither
    # drone having moved from it, the exact test is not even run
    assert bp.touching(pairs, np.array([0.7, 4.7]), far2, 1e-9, alive, p0, p0, 0.3)[0].size == 0
    far2[:] = 0.35 ** 2  # both may have come 0.35 m closer: 0.7 is within reach, tested
    assert bp.touching(pairs, np.array([0.7, 4.7]), far2, 1e-9, alive, p0, p0,
                       0.3)[0].tolist() == [[0, 1]]
    alive[1] = False
    assert bp.touching(pairs, gaps, far2, 1e-9, alive, p0, p0, 0.3)[0].size == 0


def test_pair_gaps():
    points = _rows(np.array([[0.0, 0, 0], [3.0, 4.0, 0], [0, 0, 1.0]]))
    gaps = bp.pair_gaps(points, np.array([[0, 1], [0, 2]]), 0.3)
    np.testing.assert_allclose(gaps, [4.7, 0.7])
