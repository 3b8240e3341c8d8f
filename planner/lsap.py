"""The linear sum assignment in numpy, for small dense problems.

``linear_sum_assignment(cost)`` returns what ``scipy.optimize.linear_sum_assignment`` returns,
index for index (the same algorithm with the same tie-breaking: Crouse's shortest augmenting
path, as scipy's ``rectangular_lsap.cpp`` implements it; each Dijkstra step is one numpy pass
over the columns still unlabelled). It exists because importing ``scipy.optimize`` costs
about 0.5 CPU-seconds, most of a 16-drone student script's start-up, paid again by every
graded run in the sandbox. Its cost is O(N^2) numpy steps (16 x 16: 2 ms, 200 x 200: 0.1 s,
against scipy's 0.02 and 3 ms), so :func:`solve` uses it only while that is cheaper than
importing scipy: small matrices, scipy.optimize not loaded yet, and at most
:data:`PORT_BUDGET_S` spent in it so far (a loop of many calls then moves to scipy). The result
is the same either way.

Reference: Crouse D. F., "On implementing 2D rectangular assignment algorithms", IEEE
Transactions on Aerospace and Electronic Systems 52(4), 2016, pp. 1679-1696.
"""

from __future__ import annotations

import sys
import time

import numpy as np

#: Largest matrix (entries) the port solves: beyond it scipy is cheaper, import included.
PORT_LIMIT = 40_000
#: CPU seconds the port may spend in one process before scipy (whose import costs about as
#: much) takes over.
PORT_BUDGET_S = 0.5
_port_spent_s = 0.0


def _scipy_loaded() -> bool:
    return "scipy.optimize" in sys.modules


def solve(cost: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The minimum-cost matching of ``cost`` as ``scipy.optimize.linear_sum_assignment``
    returns it: by the numpy port while that is cheaper than importing scipy (see the module
    docstring), else by scipy. The same rows and columns, and the same errors, either way."""
    global _port_spent_s
    if np.size(cost) <= PORT_LIMIT and _port_spent_s < PORT_BUDGET_S and not _scipy_loaded():
        start = time.process_time()
        try:
            return linear_sum_assignment(cost)
        finally:
            _port_spent_s += time.process_time() - start
    from scipy.optimize import linear_sum_assignment as scipy_solve

    return scipy_solve(cost)


def linear_sum_assignment(cost: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Rows and columns of the minimum-cost matching of ``cost`` (R, C): ``min(R, C)`` pairs,
    rows ascending. ``inf`` entries are forbidden pairs; ValueError on NaN or ``-inf``
    entries, or when no full matching avoids the forbidden pairs."""
    cost = np.asarray(cost, dtype=np.float64)
    if cost.ndim != 2:
        raise ValueError(f"expected a matrix (2-D array), got a {cost.ndim}-D array")
    transpose = cost.shape[1] < cost.shape[0]
    c = np.ascontiguousarray(cost.T if transpose else cost)
    if np.isnan(c).any() or np.isneginf(c).any():
        raise ValueError("matrix contains invalid numeric entries")
    n_rows, n_cols = c.shape
    u, v = np.zeros(n_rows), np.zeros(n_cols)
    col_of_row = np.full(n_rows, -1, dtype=np.int64)
    row_of_col = np.full(n_cols, -1, dtype=np.int64)
    for current in range(n_rows):
        sink, min_val, path_cost, path, rows_seen, cols_seen = _augmenting_path(
            c, u, v, row_of_col, current)
        u[current] += min_val
        others = rows_seen.copy()
        others[current] = False
        u[others] += min_val - path_cost[col_of_row[others]]
        v[cols_seen] -= min_val - path_cost[cols_seen]
        j = sink
        while True:  # flip the augmenting path
            i = int(path[j])
            row_of_col[j] = i
            col_of_row[i], j = j, int(col_of_row[i])
            if i == current:
                break
    if transpose:
        order = np.argsort(col_of_row, kind="stable")
        return col_of_row[order], order.astype(np.int64)
    return np.arange(n_rows, dtype=np.int64), col_of_row


def _augmenting_path(c: np.ndarray, u: np.ndarray, v: np.ndarray, row_of_col: np.ndarray,
                     start: int) -> tuple[int, float, np.ndarray, np.ndarray, np.ndarray,
                                          np.ndarray]:
    """Dijkstra on the reduced costs from row ``start`` to the nearest free column: that
    column, the path's length, the labels (length, predecessor row) and the rows and
    columns it scanned. Ties: the free column scanned last, else the first one scanned."""
    n_rows, n_cols = c.shape
    remaining = np.arange(n_cols - 1, -1, -1)  # reversed: a constant matrix gives the identity
    n_remaining = n_cols
    path_cost = np.full(n_cols, np.inf)
    path = np.full(n_cols, -1, dtype=np.int64)
    rows_seen, cols_seen = np.zeros(n_rows, dtype=bool), np.zeros(n_cols, dtype=bool)
    min_val, i = 0.0, start
    while True:
        rows_seen[i] = True
        cols = remaining[:n_remaining]
        reduced = min_val + c[i, cols] - u[i] - v[cols]
        shorter = reduced < path_cost[cols]
        path[cols[shorter]] = i
        path_cost[cols[shorter]] = reduced[shorter]
        labels = path_cost[cols]
        lowest = labels.min()
        if lowest == np.inf:
            raise ValueError("cost matrix is infeasible")
        ties = np.flatnonzero(labels == lowest)
        free = ties[row_of_col[cols[ties]] == -1]
        index = int(free[-1] if len(free) else ties[0])
        min_val = float(lowest)
        j = int(cols[index])
        cols_seen[j] = True
        n_remaining -= 1
        remaining[index] = remaining[n_remaining]
        if row_of_col[j] == -1:
            return j, min_val, path_cost, path, rows_seen, cols_seen
        i = int(row_of_col[j])
