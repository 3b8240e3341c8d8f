"""planner.lsap: the numpy Hungarian gives scipy's answer index for index."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import linear_sum_assignment as scipy_lsap

from planner.lsap import linear_sum_assignment


def _matrices(rng: np.random.Generator):
    for trial in range(600):
        rows, cols = (int(x) for x in rng.integers(1, 13, 2))
        kind = trial % 4
        if kind == 0:  # continuous: a unique optimum
            yield rng.random((rows, cols))
        elif kind == 1:  # few distinct values: many optima, so tie-breaking shows
            yield rng.integers(0, 3, (rows, cols)).astype(float)
        elif kind == 2:  # squared distances between points on a grid (ties, as in shows)
            s = rng.integers(0, 4, (rows, 3)).astype(float)
            g = rng.integers(0, 4, (cols, 3)).astype(float)
            yield ((s[:, None] - g[None]) ** 2).sum(-1)
        else:  # forbidden pairs
            m = rng.integers(0, 4, (rows, cols)).astype(float)
            m[rng.random((rows, cols)) < 0.2] = np.inf
            yield m


def test_it_returns_scipys_rows_and_columns():
    rng = np.random.default_rng(7)
    compared = 0
    for m in _matrices(rng):
        try:
            expected = scipy_lsap(m)
        except ValueError:
            with pytest.raises(ValueError, match="infeasible"):
                linear_sum_assignment(m)
            continue
        rows, cols = linear_sum_assignment(m)
        np.testing.assert_array_equal(rows, expected[0])
        np.testing.assert_array_equal(cols, expected[1])
        compared += 1
    assert compared > 500


def test_a_constant_matrix_gives_the_identity():
    rows, cols = linear_sum_assignment(np.ones((4, 4)))
    np.testing.assert_array_equal(cols, np.arange(4))


@pytest.mark.parametrize("bad", [np.nan, -np.inf])
def test_invalid_entries_are_refused(bad):
    m = np.ones((3, 3))
    m[1, 2] = bad
    with pytest.raises(ValueError, match="invalid numeric entries"):
        linear_sum_assignment(m)


def test_a_vector_is_refused():
    with pytest.raises(ValueError, match="2-D"):
        linear_sum_assignment(np.ones(3))


def test_solve_moves_to_scipy_once_the_port_has_cost_as_much_as_its_import(monkeypatch):
    """``solve`` gives the same answer by either route; it leaves the port once scipy is
    loaded (here it is: this module imports it) or the port's budget is spent."""
    import planner.lsap as lsap

    m = np.random.default_rng(5).integers(0, 3, (9, 7)).astype(float)
    calls = []
    monkeypatch.setattr(lsap, "linear_sum_assignment",
                        lambda cost: calls.append(1) or linear_sum_assignment(cost))
    expected = scipy_lsap(m)
    np.testing.assert_array_equal(lsap.solve(m)[1], expected[1])
    assert calls == []  # scipy.optimize is loaded in this process: scipy solves it
    monkeypatch.setattr(lsap, "_scipy_loaded", lambda: False)
    monkeypatch.setattr(lsap, "_port_spent_s", 0.0)
    np.testing.assert_array_equal(lsap.solve(m)[1], expected[1])
    assert calls == [1]  # not loaded, budget left: the port
    monkeypatch.setattr(lsap, "_port_spent_s", lsap.PORT_BUDGET_S)
    np.testing.assert_array_equal(lsap.solve(m)[1], expected[1])
    assert calls == [1]  # budget spent: scipy
