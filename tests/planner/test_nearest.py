"""planner.nearest: the numpy route and the KD-tree route agree; small sets need no scipy."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from planner import nearest as nearest_module
from planner.nearest import closest_pair, nearest


@pytest.fixture(params=["numpy", "tree"])
def route(request, monkeypatch):
    if request.param == "tree":
        monkeypatch.setattr(nearest_module, "BRUTE_LIMIT", 0)
    return request.param


def test_nearest_finds_the_k_closest_in_order(route):
    rng = np.random.default_rng(3)
    points, queries = rng.random((40, 3)) * 10, rng.random((25, 3)) * 10
    dist, idx = nearest(points, queries, 4)
    full = np.linalg.norm(queries[:, None] - points[None], axis=2)
    assert dist.shape == idx.shape == (25, 4)
    np.testing.assert_allclose(dist, np.sort(full, axis=1)[:, :4], rtol=1e-12)
    np.testing.assert_allclose(np.take_along_axis(full, idx, axis=1), dist, rtol=1e-12)


def test_nearest_with_k_one_is_still_two_dimensional(route):
    dist, idx = nearest(np.eye(3), np.array([[0.9, 0.0, 0.0]]))
    assert idx.tolist() == [[0]] and dist.shape == (1, 1)


def test_nearest_refuses_more_neighbours_than_points():
    with pytest.raises(ValueError, match="k must be between 1 and the 2 points"):
        nearest(np.zeros((2, 3)), np.zeros((1, 3)), 3)


def test_closest_pair_names_the_pair(route):
    points = np.array([[0.0, 0, 0], [5, 0, 0], [5, 0.5, 0], [9, 9, 9]])
    assert closest_pair(points) == (pytest.approx(0.5), (1, 2))


def test_closest_pair_of_duplicates_is_two_different_points(route):
    d, (i, j) = closest_pair(np.array([[1.0, 1, 1], [3, 3, 3], [1, 1, 1]]))
    assert d == 0.0 and {i, j} == {0, 2}


def test_closest_pair_of_one_point_is_infinite():
    assert closest_pair(np.zeros((1, 3))) == (float("inf"), (0, 0))


def test_a_small_student_script_starts_without_scipy():
    """A 16-drone script's planning (formation, min-sum-squares, greedy) imports no scipy:
    its import would be most of every graded run's start-up."""
    code = (
        "import sys\n"
        "from planner.assignment import greedy, min_sum_squares\n"
        "from planner.formations import grid, line, polygon, ring\n"
        "starts = grid(16, 2.0).points\n"
        "goals = ring(16, 2.0, radius_m=6.0, plane='horizontal', center_m=(0, 0, 6)).points\n"
        "min_sum_squares(starts, goals); greedy(starts, goals)\n"
        "line(8, 2.0); polygon(5, 2.0)\n"
        "print(sorted(m for m in sys.modules if m.split('.')[0] == 'scipy'))\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True)
    assert out.stdout.strip() == "[]"
