"""Which drone flies to which goal.

Three methods, one result type (:class:`Assignment`):

* :func:`min_sum_squares` — minimises the sum of squared flight distances (the Hungarian
  assignment CAPT needs: with it, straight synchronised flights never cross closer than the
  start/goal spacing allows). Exact.
* :func:`bottleneck` — minimises the longest single flight (the makespan), then, among the
  assignments achieving it, the sum of squares.
* :func:`greedy` — the baseline: repeatedly pair the closest free drone and goal.
* :func:`auction` — min-sum-squares to within a certified gap, fast for record-size shows.

There may be more drones than goals: every goal gets a drone, the extra drones get none
(``goal_of == -1``) and the caller's choice ``extra="hold"`` (stay where they are) or
``extra="land"`` (descend where they are) is recorded for the planner. Fewer drones than
goals is an error.

Memory: up to ``DENSE_LIMIT`` drone-goal pairs (2000 x 2000, 32 MB per float64 matrix) the
exact dense Hungarian (``scipy.optimize.linear_sum_assignment``) is used. Beyond it no N x M
matrix is built: the Hungarian (LAPJVsp) runs on a sparse candidate graph (each drone's and
each goal's ``k`` nearest partners, plus a rank matching so that a full matching exists) and
is proven optimal by LP duality — the duals of the
restricted problem are computed (Bellman-Ford on the difference constraints) and every
excluded pair is priced with a nearest-neighbour query in a lifted 4-D space; violating pairs
are added and the problem re-solved until none is left. Memory is O((N + M) k). Measured
(bench/assign.py, ground grid to sky canvas): 1000 drones 0.7 s; 5000 drones 31 s and 36 MB
against 124 s and 191 MB for the dense Hungarian — too slow beyond that.

Above ``EXACT_LIMIT`` pairs (2000 x 2000) ``min_sum_squares`` therefore uses :func:`auction`
by default (``exact=True`` forces the proven route, ``exact=False`` the auction): Bertsekas'
epsilon-scaling auction with Jacobi bidding over all drones through a lifted KD-tree, within
``N * eps_final`` of the optimum (default: a relative gap of at most 1e-6), memory O(N + M).

Start-up: small problems run on numpy alone — the dense Hungarian through
:func:`planner.lsap.solve` (a numpy port that gives scipy's result index for index, used while
it is cheaper than importing scipy), neighbour queries through :mod:`planner.nearest` (brute
force up to its ``BRUTE_LIMIT`` pairs) — and scipy is imported inside the functions for larger
ones: a 16-drone student script then starts without scipy's 0.5-1 CPU-second import, which
every graded run in the sandbox would pay again.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import Literal

import numpy as np

from planner import lsap
from planner.nearest import nearest

Extra = Literal["hold", "land"]
EXTRA_CHOICES: tuple[str, ...] = ("hold", "land")

#: Largest N * M solved with a dense cost matrix.
DENSE_LIMIT = 4_000_000
#: Nearest partners per drone and per goal in the first sparse candidate graph.
CANDIDATES_K = 8
#: Largest number of pairs the bottleneck search holds when it builds the full threshold
#: graph (about 40 bytes a pair); beyond it, it searches the candidate graph instead.
EDGE_BUDGET = 4_000_000
#: Pricing rounds before the sparse solver gives up (it converges in a handful).
MAX_PRICING_ROUNDS = 30
#: Largest N * M that ``min_sum_squares`` solves exactly by default; beyond it, the auction.
EXACT_LIMIT = 4_000_000
#: The auction's bid increment is divided by this each scaling phase.
AUCTION_EPS_FACTOR = 5.0
#: Nearest lifted drones each auction bidder re-values on a tree built at older prices.
STALE_K = 8
#: Default auction target: optimality gap at most this fraction of a lower bound on the cost.
AUCTION_REL_GAP = 1e-6


@dataclass(frozen=True)
class Assignment:
    """Drone ``i`` flies to goal ``goal_of[i]`` (-1: no goal; it holds or lands per ``extra``).

    ``distance_m`` (N,) is each drone's straight-line distance to its goal (NaN without one);
    ``cost_sum_squares`` (m^2) and ``max_distance_m`` are over assigned drones. ``exact`` says
    the result is proven optimal for the method's objective (greedy: it is the greedy result).
    ``optimality_gap_m2``: a certified upper bound on ``cost_sum_squares`` minus the optimum
    (0 when min-sum-squares is proven exact; None where no bound is computed).
    """

    goal_of: np.ndarray
    distance_m: np.ndarray
    method: str
    extra: Extra
    cost_sum_squares: float
    max_distance_m: float
    exact: bool
    optimality_gap_m2: float | None = None

    @property
    def n_drones(self) -> int:
        return int(self.goal_of.shape[0])

    @property
    def unassigned(self) -> np.ndarray:
        """Ids of drones with no goal (int64, ascending)."""
        return np.flatnonzero(self.goal_of < 0)

    def drone_of(self, n_goals: int) -> np.ndarray:
        """Inverse map (n_goals,): which drone flies to each goal."""
        inv = np.full(n_goals, -1, dtype=np.int64)
        assigned = self.goal_of >= 0
        inv[self.goal_of[assigned]] = np.flatnonzero(assigned)
        return inv

    def targets(self, starts: np.ndarray, goals: np.ndarray, ground_z_m: float = 0.0
                ) -> np.ndarray:
        """Where each drone ends (N, 3): its goal; without one, its start (``hold``) or the
        ground below its start (``land``)."""
        out = np.array(starts, dtype=np.float64)
        assigned = self.goal_of >= 0
        out[assigned] = np.asarray(goals, dtype=np.float64)[self.goal_of[assigned]]
        if self.extra == "land":
            out[~assigned, 2] = ground_z_m
        return out


def as_points(name: str, a: np.ndarray) -> np.ndarray:
    """``a`` as float64 (K, 3) metres, K >= 1 and finite; ValueError naming ``name`` otherwise."""
    arr = np.asarray(a, dtype=np.float64)
    if arr.ndim != 2 or arr.shape[1] != 3 or len(arr) == 0:
        raise ValueError(f"{name} must have shape (K, 3) with K >= 1, got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite")
    return arr


def _inputs(starts: np.ndarray, goals: np.ndarray, extra: str) -> tuple[np.ndarray, np.ndarray]:
    s, g = as_points("starts", starts), as_points("goals", goals)
    if len(s) < len(g):
        raise ValueError(f"{len(g)} goals but only {len(s)} drones: every goal needs a drone "
                         f"(use a formation of at most {len(s)} points)")
    if extra not in EXTRA_CHOICES:
        raise ValueError(f"extra must be one of {', '.join(EXTRA_CHOICES)}, got {extra!r}")
    return s, g


def _result(starts: np.ndarray, goals: np.ndarray, rows: np.ndarray, cols: np.ndarray,
            method: str, extra: Extra, exact: bool) -> Assignment:
    goal_of = np.full(len(starts), -1, dtype=np.int64)
    goal_of[rows] = cols
    dist = np.full(len(starts), np.nan)
    dist[rows] = np.linalg.norm(starts[rows] - goals[cols], axis=1)
    return Assignment(goal_of, dist, method, extra, float(np.sum(dist[rows] ** 2)),
                      float(np.max(dist[rows])), bool(exact))


# ------------------------------------------------------------------ sparse candidate graph
def _sq(starts: np.ndarray, goals: np.ndarray, rows: np.ndarray, cols: np.ndarray) -> np.ndarray:
    diff = starts[rows] - goals[cols]
    return np.einsum("ij,ij->i", diff, diff)


def _knn_edges(starts: np.ndarray, goals: np.ndarray, k: int) -> tuple[np.ndarray, np.ndarray]:
    """Each drone's k nearest goals and each goal's k nearest drones, as (rows, cols).

    With equal counts the sum of squares does not change when all goals move together, so
    the goals are shifted onto the drones' centroid first: neighbours then reflect shape."""
    from scipy.spatial import cKDTree

    shifted = goals + (starts.mean(0) - goals.mean(0) if len(starts) == len(goals) else 0.0)
    kg, ks = min(k, len(goals)), min(k, len(starts))
    _, gi = cKDTree(shifted).query(starts, k=kg)
    _, si = cKDTree(starts).query(shifted, k=ks)
    rows = np.concatenate([np.repeat(np.arange(len(starts)), kg), si.reshape(-1)])
    cols = np.concatenate([gi.reshape(-1), np.repeat(np.arange(len(goals)), ks)])
    return _unique_edges(rows, cols, len(goals))


def _unique_edges(rows: np.ndarray, cols: np.ndarray, m: int) -> tuple[np.ndarray, np.ndarray]:
    key = np.unique(rows.astype(np.int64) * m + cols)
    return key // m, key % m


def _match(shape: tuple[int, int], rows: np.ndarray, cols: np.ndarray,
           weight: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
    """Minimum-weight full matching on the given edges (weights >= 0), or None if none
    covers every goal. Returns (drone ids, goal ids)."""
    from scipy.sparse import csr_matrix
    from scipy.sparse.csgraph import min_weight_full_bipartite_matching

    graph = csr_matrix((weight + 1.0, (rows, cols)), shape=shape)  # +1: no zero = no edge
    try:
        r, c = min_weight_full_bipartite_matching(graph)
    except ValueError:
        return None
    return np.asarray(r, dtype=np.int64), np.asarray(c, dtype=np.int64)


def _bellman_ford(n_nodes: int, src: np.ndarray, dst: np.ndarray, w: np.ndarray,
                  tol: float) -> np.ndarray:
    """Shortest distances from a virtual source joined to every node by a 0 edge, vectorized
    over edges. Raises RuntimeError on a negative cycle (cannot happen at an optimum)."""
    order = np.argsort(dst, kind="stable")
    src, dst, w = src[order], dst[order], w[order]
    heads, starts = np.unique(dst, return_index=True)
    d = np.zeros(n_nodes)
    for _ in range(n_nodes + 1):
        best = np.minimum.reduceat(d[src] + w, starts)
        better = best < d[heads] - tol
        if not np.any(better):
            return d
        d[heads[better]] = best[better]
    raise RuntimeError("assignment duals: negative cycle (the matching is not optimal)")


def _duals(starts: np.ndarray, goals: np.ndarray, rows: np.ndarray, cols: np.ndarray,
           cost: np.ndarray, goal_of: np.ndarray, tol: float) -> tuple[np.ndarray, np.ndarray]:
    """LP duals (u (N,), v (M,)) with u_i + v_j <= c_ij on every candidate edge, equality on
    the matching and u_i <= 0 (u_i = 0 for drones left without a goal).

    Difference constraints on v over goal nodes plus a node F for "no goal" (v_F = 0):
    matched drone i with goal g: v_j - v_g <= c_ij - c_ig and v_F - v_g <= -c_ig;
    unmatched drone i: v_j - v_F <= c_ij."""
    m = len(goals)
    own = goal_of[rows]
    matched_edge = own >= 0
    own_cost = np.zeros(len(starts))
    assigned = goal_of >= 0
    own_cost[assigned] = _sq(starts, goals, np.flatnonzero(assigned), goal_of[assigned])
    src = np.where(matched_edge, own, m)
    w = np.where(matched_edge, cost - own_cost[rows], cost)
    keep = ~(matched_edge & (cols == own))
    drones = np.flatnonzero(assigned)
    src = np.concatenate([src[keep], goal_of[drones]])
    dst = np.concatenate([cols[keep], np.full(len(drones), m)])
    w = np.concatenate([w[keep], -own_cost[drones]])
    d = _bellman_ford(m + 1, src, dst, w, tol)
    v = d[:m] - d[m]
    u = np.zeros(len(starts))
    u[assigned] = own_cost[assigned] - v[goal_of[assigned]]
    return u, v


def _price(starts: np.ndarray, goals: np.ndarray, u: np.ndarray, v: np.ndarray, k: int,
           tol: float) -> tuple[np.ndarray, np.ndarray]:
    """Pairs with negative reduced cost c_ij - u_i - v_j, up to k per drone (most negative
    first). Lifting goal j to (g_j, sqrt(V - v_j)) makes |s_i - g_j|^2 + V - v_j a squared
    distance, so each drone's most negative pairs are its nearest lifted goals."""
    from scipy.spatial import cKDTree

    top = float(v.max())
    lifted = np.column_stack([goals, np.sqrt(np.maximum(top - v, 0.0))])
    kk = min(k, len(goals))
    d, j = cKDTree(lifted).query(np.column_stack([starts, np.zeros(len(starts))]), k=kk)
    d, j = d.reshape(len(starts), kk), j.reshape(len(starts), kk)
    violated = d**2 < (top + u)[:, None] - tol
    rows = np.broadcast_to(np.arange(len(starts))[:, None], j.shape)[violated]
    return rows, j[violated]


def _rank_matching(starts: np.ndarray, goals: np.ndarray) -> np.ndarray:
    """A cheap full matching (drone per goal, (M,)): both sets ordered along their common
    principal axis and paired by rank (drones spread evenly over the ranks when N > M)."""
    both = np.vstack([starts - starts.mean(0), goals - goals.mean(0)])
    axis = np.linalg.svd(both, full_matrices=False)[2][0]
    by_start = np.argsort(starts @ axis, kind="stable")
    by_goal = np.argsort(goals @ axis, kind="stable")
    picks = by_start[(np.arange(len(goals)) * len(starts)) // len(goals)]
    drone = np.empty(len(goals), dtype=np.int64)
    drone[by_goal] = picks
    return drone


def _reduced(cost: np.ndarray, rows: np.ndarray, cols: np.ndarray, u: np.ndarray,
             v: np.ndarray, square: bool) -> np.ndarray:
    """Edge weights for LAPJVsp with the same optimum as ``cost`` but better conditioned:
    minus the goal duals v (every goal is matched once) and, when every drone is matched
    too, minus the drone duals u; shifted to be >= 0. (LAPJVsp is very slow on raw
    geometric costs and fast once they are reduced.)"""
    red = cost - v[cols] - (u[rows] if square else 0.0)
    return red - red.min()


def _sparse_min_sum_squares(starts: np.ndarray, goals: np.ndarray
                            ) -> tuple[np.ndarray, np.ndarray, bool]:
    """Min-sum-squares without an N x M matrix: solve on a candidate graph (k nearest
    partners plus a rank matching, so a full matching exists), price every excluded pair
    with the duals, add the violating ones, repeat. Returns (drones, goals, proven
    optimal); the last is False only if ``MAX_PRICING_ROUNDS`` ran out (the best matching
    so far is returned)."""
    n, m = len(starts), len(goals)
    rows, cols = _knn_edges(starts, goals, CANDIDATES_K)
    seed = _rank_matching(starts, goals)  # any full matching keeps the graph feasible
    rows, cols = _unique_edges(np.concatenate([rows, seed]),
                               np.concatenate([cols, np.arange(m)]), m)
    u, v = np.zeros(n), None
    for _ in range(MAX_PRICING_ROUNDS):
        cost = _sq(starts, goals, rows, cols)
        if v is None:  # first round: reduce each goal's column by its cheapest edge
            v = np.full(m, np.inf)
            np.minimum.at(v, cols, cost)
        matched = _match((n, m), rows, cols, _reduced(cost, rows, cols, u, v, n == m))
        if matched is None:  # cannot happen: edges are only ever added
            raise RuntimeError("sparse assignment: the candidate graph lost its matching")
        goal_of = np.full(n, -1, dtype=np.int64)
        goal_of[matched[0]] = matched[1]
        tol = 1e-9 * max(float(cost.max()), 1.0)
        u, v = _duals(starts, goals, rows, cols, cost, goal_of, tol)
        new_rows, new_cols = _price(starts, goals, u, v, CANDIDATES_K, tol)
        size = len(rows)
        rows, cols = _unique_edges(np.concatenate([rows, new_rows]),
                                   np.concatenate([cols, new_cols]), m)
        if len(rows) == size:  # nothing priced out: optimal over all N x M pairs
            return matched[0], matched[1], True
    return matched[0], matched[1], False


# ------------------------------------------------------------------- epsilon-scaling auction
def _lifted_min(starts: np.ndarray, goals: np.ndarray, price: np.ndarray, k: int = 1
                ) -> tuple[np.ndarray, np.ndarray]:
    """For every goal j, the k smallest of |s_i - g_j|^2 + price_i over ALL drones i
    (price >= 0, m^2), as (values (M, k), drones (M, k)): the nearest neighbours of (g_j, 0)
    among the lifted drones (s_i, sqrt(price_i)). No N x M matrix."""
    from scipy.spatial import cKDTree

    lifted = np.column_stack([starts, np.sqrt(price)])
    tree = cKDTree(lifted, balanced_tree=False, compact_nodes=False)  # built every round
    d, i = tree.query(np.column_stack([goals, np.zeros(len(goals))]), k=k)
    return np.reshape(d, (len(goals), k)) ** 2, np.reshape(i, (len(goals), k))


def _auction_phase(starts: np.ndarray, goals: np.ndarray, price: np.ndarray,
                   owner: np.ndarray, holds: np.ndarray, eps: float) -> None:
    """One forward auction at bid increment ``eps`` (m^2). Bidders are the M goals plus
    N - M "no goal" bidders (cost 0 to every drone), so the problem is square. Every free
    goal bids at once (Jacobi) for its best drone over ALL drones (lifted nearest
    neighbours, no candidate graph), raising its price by the margin to the second best
    plus ``eps``; a drone goes to its highest bid. The F free no-goal bidders, all alike,
    take the F cheapest drones at the (F+1)-th lowest price plus ``eps``. Updates ``price``
    (N,), ``owner`` (N,: bidder holding each drone, -1 for none) and ``holds`` (N,: drone
    held by each bidder, goals first) in place until every bidder holds a drone. Invariant
    (eps-CS): each bidder's drone is within ``eps`` of its best value cost + price."""
    m = len(goals)
    free = np.flatnonzero(holds < 0)
    best_two = _BestTwo(starts, goals, price)
    while len(free):
        real = free[free < m]
        if len(real):
            value, near = best_two(real)
            margin = value[:, 1] - value[:, 0] if value.shape[1] > 1 else np.zeros(len(real))
            target = near[:, 0]
            bid = price[target] + margin + eps
            order = np.lexsort((-bid, target))  # per drone, the highest bid first
            first_of_drone = np.ones(len(order), dtype=bool)
            first_of_drone[1:] = target[order][1:] != target[order][:-1]
            pick = order[first_of_drone]
            _award(target[pick], real[pick], bid[pick], price, owner, holds)
        idle = np.flatnonzero(holds[m:] < 0) + m
        if len(idle):
            part = np.argpartition(price, len(idle))
            cheapest = part[:len(idle)]
            _award(cheapest, idle, np.full(len(idle), price[part[len(idle)]] + eps),
                   price, owner, holds)
        free = np.flatnonzero(holds < 0)


class _BestTwo:
    """Each goal's two best drones (values cost + price, m^2) over all drones at the current
    prices, from a lifted KD-tree that is rebuilt only when needed. Prices only rise, so a
    tree built at older prices gives lower bounds: its ``STALE_K`` nearest, re-valued at
    today's prices, hold the exact best two whenever the second is no worse than the stale
    ``STALE_K``-th value (every drone outside is at least that). Rows failing the test
    trigger a rebuild and an exact query."""

    def __init__(self, starts: np.ndarray, goals: np.ndarray, price: np.ndarray) -> None:
        self.starts, self.goals, self.price = starts, goals, price
        self._build()

    def _build(self) -> None:
        from scipy.spatial import cKDTree

        lifted = np.column_stack([self.starts, np.sqrt(self.price)])
        self.tree = cKDTree(lifted, balanced_tree=False, compact_nodes=False)
        self.built_at = self.price.copy()

    def _query(self, rows: np.ndarray, k: int) -> tuple[np.ndarray, np.ndarray]:
        q = np.column_stack([self.goals[rows], np.zeros(len(rows))])
        d, i = self.tree.query(q, k=k)
        return np.reshape(d, (len(rows), k)) ** 2, np.reshape(i, (len(rows), k))

    def __call__(self, rows: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        n = len(self.starts)
        k = min(STALE_K, n)
        stale, near = self._query(rows, k)
        value = stale + (self.price[near] - self.built_at[near])
        order = np.argsort(value, axis=1, kind="stable")[:, :2]
        value, near = np.take_along_axis(value, order, 1), np.take_along_axis(near, order, 1)
        bad = np.flatnonzero(value[:, -1] > stale[:, -1]) if k < n else np.zeros(0, int)
        if len(bad):
            self._build()
            value[bad], near[bad] = self._query(rows[bad], min(2, n))
        return value, near


def _award(drones: np.ndarray, bidders: np.ndarray, bids: np.ndarray, price: np.ndarray,
           owner: np.ndarray, holds: np.ndarray) -> None:
    """Give each of ``drones`` (distinct) to its bidder at its bid; previous holders go free."""
    losers = owner[drones]
    holds[losers[losers >= 0]] = -1
    owner[drones] = bidders
    holds[bidders] = drones
    price[drones] = bids


def _dual_bound(starts: np.ndarray, goals: np.ndarray, price: np.ndarray) -> float:
    """A lower bound (m^2) on the optimum over all N x M pairs, from LP duality: for any
    drone prices p (N,) >= 0, sum_j min_i (c_ij + p_i) + (N - M) min_i p_i - sum_i p_i
    (the last two terms: the no-goal bidders' duals)."""
    extra = (len(starts) - len(goals)) * float(price.min())
    return float(np.sum(_lifted_min(starts, goals, price)[0]) + extra - np.sum(price))


def _auction_solve(starts: np.ndarray, goals: np.ndarray, eps_final: float | None
                   ) -> tuple[np.ndarray, float]:
    """Epsilon-scaling auction; returns (drone of each goal (M,), certified gap in m^2)."""
    n, m = len(starts), len(goals)
    near = np.sqrt(_lifted_min(starts, goals, np.zeros(n))[0][:, 0])
    far = float(np.max(np.linalg.norm(goals - starts.mean(0), axis=1)))
    far += float(np.max(np.linalg.norm(starts - starts.mean(0), axis=1)))
    spread = far**2 - float(near.min()) ** 2  # >= any difference of two pair costs
    if eps_final is None:  # gap <= N * eps_final <= AUCTION_REL_GAP * (a lower bound)
        eps_final = max(AUCTION_REL_GAP * float(np.sum(near**2)) / n, 1e-12 * max(spread, 1.0))
    if not eps_final > 0:
        raise ValueError(f"eps_final must be > 0 (m^2), got {eps_final}")
    price = np.zeros(n)
    eps = max(spread / AUCTION_EPS_FACTOR**2, eps_final)
    while True:
        owner, holds = np.full(n, -1, dtype=np.int64), np.full(n, -1, dtype=np.int64)
        _auction_phase(starts, goals, price, owner, holds, eps)
        if eps <= eps_final:
            break
        eps = max(eps / AUCTION_EPS_FACTOR, eps_final)
    primal = float(np.sum(_sq(starts, goals, holds[:m], np.arange(m))))
    return holds[:m], max(primal - _dual_bound(starts, goals, price), 0.0)


def auction(starts: np.ndarray, goals: np.ndarray, *, extra: Extra = "hold",
            eps_final: float | None = None) -> Assignment:
    """Near-optimal min-sum-of-squares assignment by Bertsekas' epsilon-scaling auction.

    ``starts`` (N, 3), ``goals`` (M, 3) metres, N >= M. No N x M matrix and no candidate
    graph: every free goal bids at once (Jacobi, vectorized) for its best drone over all
    drones, found with a lifted KD-tree query (see :func:`_auction_phase`); the N - M drones
    left over go to "no goal" bidders. The bid increment ``eps`` (m^2) starts at the cost
    spread / ``AUCTION_EPS_FACTOR``^2 and is divided by ``AUCTION_EPS_FACTOR`` each phase
    down to ``eps_final``. Memory O(N + M).

    Guarantee: the sum of squares is within ``N * eps_final`` of the optimum over all pairs
    (eps-complementary slackness). Default ``eps_final``: ``AUCTION_REL_GAP`` times a lower
    bound on the cost (each goal's squared distance to its nearest drone, summed) over N,
    so the relative gap is at most ``AUCTION_REL_GAP``. ``optimality_gap_m2`` is a certified
    a-posteriori bound (the cost minus an LP-dual lower bound), and ``exact`` is True only
    when it is below 1e-9 of the cost. Deterministic."""
    s, g = _inputs(starts, goals, extra)
    drone_of_goal, gap = _auction_solve(s, g, eps_final)
    out = _result(s, g, drone_of_goal, np.arange(len(g)), "auction", extra, False)
    return replace(out, exact=gap <= 1e-9 * max(out.cost_sum_squares, 1.0),
                   optimality_gap_m2=gap)


# ------------------------------------------------------------------------- the methods
def min_sum_squares(starts: np.ndarray, goals: np.ndarray, *, extra: Extra = "hold",
                    dense_limit: int = DENSE_LIMIT, exact: bool | None = None) -> Assignment:
    """The assignment minimising the sum of squared distances. ``starts`` (N, 3), ``goals``
    (M, 3) metres, N >= M.

    ``exact``: True — proven optimal (dense Hungarian up to ``dense_limit`` pairs, else the
    sparse solver with pricing; slow beyond a few thousand drones on hard geometry); False —
    the :func:`auction` (near-optimal with a certified ``optimality_gap_m2``, fast at 16 000
    drones); None (default) — exact up to ``EXACT_LIMIT`` pairs (2000 x 2000), the auction
    beyond. The result's ``exact`` says whether optimality was proven."""
    s, g = _inputs(starts, goals, extra)
    if exact is False or (exact is None and len(s) * len(g) > EXACT_LIMIT):
        return replace(auction(s, g, extra=extra), method="min_sum_squares")
    if len(s) * len(g) <= dense_limit:
        rows, cols = _dense_min_sum_squares(s, g)
        proven = True
    else:
        rows, cols, proven = _sparse_min_sum_squares(s, g)
    out = _result(s, g, rows, cols, "min_sum_squares", extra, proven)
    return replace(out, optimality_gap_m2=0.0) if proven else out


def _dense_min_sum_squares(s: np.ndarray, g: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The exact Hungarian on the N x M squared distances (m^2), by :func:`planner.lsap.solve`;
    the distances by numpy for matrices the port may take, by scipy's ``cdist`` beyond."""
    if len(s) * len(g) <= lsap.PORT_LIMIT:
        diff = s[:, None, :] - g[None, :, :]
        return lsap.solve(np.einsum("ijk,ijk->ij", diff, diff))
    from scipy.spatial.distance import cdist

    return lsap.solve(cdist(s, g, "sqeuclidean"))


def _threshold_graph(s: np.ndarray, g: np.ndarray, radius: float, fallback: Assignment
                     ) -> tuple[np.ndarray, np.ndarray, bool]:
    """Every pair within ``radius`` if there are at most ``EDGE_BUDGET`` (complete: exact),
    else the k-nearest candidate graph plus the ``fallback`` assignment's pairs."""
    from scipy.spatial import cKDTree

    ts, tg = cKDTree(s), cKDTree(g)
    if ts.count_neighbors(tg, radius) <= EDGE_BUDGET:
        pairs = ts.sparse_distance_matrix(tg, radius, output_type="ndarray")
        return pairs["i"].astype(np.int64), pairs["j"].astype(np.int64), True
    rows, cols = _knn_edges(s, g, 4 * CANDIDATES_K)
    held = np.flatnonzero(fallback.goal_of >= 0)
    rows, cols = _unique_edges(np.concatenate([rows, held]),
                               np.concatenate([cols, fallback.goal_of[held]]), len(g))
    dist = np.sqrt(_sq(s, g, rows, cols))
    keep = dist <= radius
    return rows[keep], cols[keep], False


def _covers_goals(n: int, m: int, rows: np.ndarray, cols: np.ndarray) -> bool:
    from scipy.sparse import csr_matrix
    from scipy.sparse.csgraph import maximum_bipartite_matching

    graph = csr_matrix((np.ones(len(rows), dtype=np.int8), (cols, rows)), shape=(m, n))
    return bool(np.all(maximum_bipartite_matching(graph, perm_type="column") >= 0))


def _tie_break(n: int, m: int, rows: np.ndarray, cols: np.ndarray, cost: np.ndarray
               ) -> tuple[np.ndarray, np.ndarray]:
    """Minimum sum of squares using only the given pairs (a full matching exists): dense
    Hungarian with the other pairs forbidden when N * M fits ``DENSE_LIMIT``, else LAPJVsp
    on column-reduced costs."""
    if n * m <= DENSE_LIMIT:
        full = np.full((n, m), np.inf)
        full[rows, cols] = cost
        r, c = lsap.solve(full)
        return np.asarray(r, dtype=np.int64), np.asarray(c, dtype=np.int64)
    v = np.full(m, np.inf)
    np.minimum.at(v, cols, cost)
    matched = _match((n, m), rows, cols, _reduced(cost, rows, cols, np.zeros(n), v, False))
    if matched is None:  # cannot happen: the search proved a full matching exists
        raise RuntimeError("bottleneck: no matching at the feasible level")
    return matched


def bottleneck(starts: np.ndarray, goals: np.ndarray, *, extra: Extra = "hold") -> Assignment:
    """The assignment minimising the longest flight (makespan), ties broken by the smallest
    sum of squares. Binary search over the distinct pair distances with a Hopcroft-Karp
    feasibility test, then the Hungarian on the pairs no longer than the bottleneck.

    Exact whenever the pairs within the min-sum-squares assignment's longest flight number
    at most ``EDGE_BUDGET`` (always for N <= 2000) or the result meets the nearest-partner
    lower bound; otherwise it is optimal over a k-nearest candidate graph and ``exact`` is
    False."""
    s, g = _inputs(starts, goals, extra)
    n, m = len(s), len(g)
    base = min_sum_squares(s, g, extra=extra)
    rows, cols, complete = _threshold_graph(s, g, base.max_distance_m * (1 + 1e-12), base)
    dist = np.sqrt(_sq(s, g, rows, cols))
    lower = float(nearest(s, g)[0].max())  # some goal is this far from every drone
    if n == m:  # and, when every drone flies, some drone is this far from every goal
        lower = max(lower, float(nearest(g, s)[0].max()))
    levels = np.unique(dist[dist >= lower - 1e-12])
    lo, hi = -1, len(levels) - 1  # levels[hi] is feasible (the base assignment fits)
    while hi - lo > 1:
        mid = (lo + hi) // 2
        keep = dist <= levels[mid]
        if _covers_goals(n, m, rows[keep], cols[keep]):
            hi = mid
        else:
            lo = mid
    keep = dist <= levels[hi]
    matched = _tie_break(n, m, rows[keep], cols[keep], dist[keep] ** 2)
    exact = complete or levels[hi] <= lower + 1e-9
    return _result(s, g, matched[0], matched[1], "bottleneck", extra, exact)


def _greedy_round(s: np.ndarray, g: np.ndarray, taken_s: np.ndarray, taken_g: np.ndarray,
                  k: int) -> list[tuple[int, int]]:
    """One round of exact greedy on the free drones and goals: every pair closer than any
    pair left out of the k-nearest candidate lists is decided, in increasing distance."""
    free_s, free_g = np.flatnonzero(~taken_s), np.flatnonzero(~taken_g)
    kg, ks = min(k, len(free_g)), min(k, len(free_s))
    d_s, j = nearest(g[free_g], s[free_s], kg)
    d_g, _ = nearest(s[free_s], g[free_g], ks)
    # a pair missing from drone i's list is at least its k-th distance away, and likewise
    # for goal j's list: pairs below the larger of the two smallest such bounds are all listed
    bound_s = d_s[:, -1].min() if kg < len(free_g) else np.inf
    bound_g = d_g.reshape(len(free_g), ks)[:, -1].min() if ks < len(free_s) else np.inf
    order = np.argsort(d_s, axis=None, kind="stable")
    order = order[d_s.reshape(-1)[order] <= max(bound_s, bound_g)]
    picked = []
    for a, b in zip(free_s[order // kg].tolist(), free_g[j.reshape(-1)[order]].tolist(),
                    strict=True):  # greedy is sequential by nature
        if not taken_s[a] and not taken_g[b]:
            taken_s[a] = taken_g[b] = True
            picked.append((a, b))
    if not picked:  # the bound sits below every listed pair: take the closest one
        i = int(np.argmin(d_s[:, 0]))
        taken_s[free_s[i]] = taken_g[free_g[j[i, 0]]] = True
        picked.append((int(free_s[i]), int(free_g[j[i, 0]])))
    return picked


def greedy(starts: np.ndarray, goals: np.ndarray, *, extra: Extra = "hold") -> Assignment:
    """Repeatedly pair the closest free drone and goal (the baseline students start from).

    Exact greedy without sorting all N x M pairs: rounds over k-nearest candidate lists,
    each deciding every pair provably closer than the pairs left out. Fast when the two
    sets overlap; slow (many rounds) for far-apart sets at large N — see the benchmark."""
    s, g = _inputs(starts, goals, extra)
    taken_s, taken_g = np.zeros(len(s), dtype=bool), np.zeros(len(g), dtype=bool)
    pairs: list[tuple[int, int]] = []
    while len(pairs) < len(g):
        pairs += _greedy_round(s, g, taken_s, taken_g, 2 * CANDIDATES_K)
    rows, cols = np.array(pairs, dtype=np.int64).T
    return _result(s, g, rows, cols, "greedy", extra, True)


METHODS: dict[str, Callable[..., Assignment]] = {
    "min_sum_squares": min_sum_squares,
    "bottleneck": bottleneck,
    "greedy": greedy,
    "auction": auction,
}


def assign(starts: np.ndarray, goals: np.ndarray, method: str = "min_sum_squares", *,
           extra: Extra = "hold") -> Assignment:
    """Dispatch to one of :data:`METHODS` by name."""
    if method not in METHODS:
        raise ValueError(f"assignment method must be one of {', '.join(METHODS)}, got {method!r}")
    return METHODS[method](starts, goals, extra=extra)
