"""Prioritized planning on a space-time grid (cooperative A*, Silver 2005).

Space is cut into cubic cells of ``cell_m``; time into steps. In one step a drone stays or moves
to one of its 6 (faces) or 26 (faces, edges, corners) neighbouring cells. Drones are planned
one after another (longest flights first); each one's path goes into a reservation table that
the later drones must respect:

* **clearance**: at every step, two drones are at least ``separation_cells`` cells apart along
  some axis (Chebyshev distance). A drone reserves the cube of cells around it, so this
  single rule also forbids vertex conflicts (same cell) and edge/swap conflicts (two drones
  trading cells), which need neighbouring cells;
* **continuous clearance**: between steps every drone moves on a straight line with the same
  time scaling, so the relative motion of a pair is a straight line too; with moves of at most
  one cell per axis the closest approach during a step is then at least
  ``(separation_cells - 1) * sqrt(2) * cell_m``; the default ``cell_m`` is chosen to make
  that exactly ``d_safe_m``;
* a drone that has arrived holds its goal for good: nobody may come near it afterwards, and it
  may only stop at its goal once nobody passes there later.

Starts and goals are snapped to the nearest cell centres (a first and a last segment, flown by
all drones together, bridge the difference). Snapped starts, and snapped goals, must be
``separation_cells`` apart: a formation too dense for the grid is first spread out — scaled up
about its bottom centre by all drones together, which only moves pairs apart — and gathered
back at the end (``meta["spread_factors"]``). If a drone finds no path, it is
moved to the front of the priority order and planning starts again (up to ``max_restarts``).

The paths are then shortcut: from each kept step all drones fly straight to the farthest later
step for which that straight, synchronized move keeps every pair ``d_safe_m`` apart (checked
exactly; the grid step itself is always safe). Each remaining segment is as short as the drone
limits allow. ``heuristic_weight`` > 1 gives weighted A* (faster, paths may be longer).
"""

from __future__ import annotations

import heapq
import itertools

import numpy as np

from planner.collision import pairwise_closest_approach
from planner.limits import DroneLimits
from planner.trajectories.goals import assign_goals, keep_apart_m
from planner.trajectories.plan import Plan, from_moves

#: Lowest altitude (m) the grid reaches, unless a start or goal is lower.
MIN_ALTITUDE_M = 0.5
_NEVER = 1 << 60


class _Grid:
    """The voxel grid: integer cell keys ``x + X * (y + Y * z)`` with a one-cell invalid border
    (so neighbour keys never need a bounds check)."""

    def __init__(self, points: np.ndarray, cell_m: float, margin_cells: int) -> None:
        lo = points.min(axis=0) - margin_cells * cell_m
        lo[2] = max(lo[2], min(points[:, 2].min(), MIN_ALTITUDE_M))
        # On the lattice of multiples of cell_m (so snapping does not depend on the bounds),
        # one cell of border below.
        self.origin = (np.floor(lo / cell_m) - 1.0) * cell_m
        self.cell_m = cell_m
        hi = points.max(axis=0) + margin_cells * cell_m
        self.shape = (np.ceil((hi - self.origin) / cell_m).astype(int) + 2).tolist()
        nx, ny, nz = self.shape
        self.strides = (1, nx, nx * ny)
        inside = np.zeros(self.shape[::-1], dtype=bool)
        inside[1:-1, 1:-1, 1:-1] = True
        self.valid = inside.reshape(-1).tolist()
        idx = np.arange(nx * ny * nz)
        self.coords = list(zip((idx % nx).tolist(), ((idx // nx) % ny).tolist(),
                               (idx // (nx * ny)).tolist(), strict=True))

    def cells_of(self, points: np.ndarray) -> np.ndarray:
        """(n, 3) integer cell coordinates nearest to ``points``."""
        return np.rint((points - self.origin) / self.cell_m).astype(np.int64)

    def key(self, cells: np.ndarray) -> np.ndarray:
        return cells @ np.array(self.strides)

    def centre(self, keys: np.ndarray) -> np.ndarray:
        c = np.array([self.coords[k] for k in keys.tolist()], dtype=np.float64).reshape(-1, 3)
        return self.origin + c * self.cell_m

    def offsets(self, cells: int) -> list[int]:
        """Key offsets of the cube of half-width ``cells`` around a cell (itself included)."""
        r = range(-cells, cells + 1)
        sx, sy, sz = self.strides
        return [dx * sx + dy * sy + dz * sz for dx, dy, dz in itertools.product(r, r, r)]

    def moves(self, connectivity: int) -> list[int]:
        """Key offsets of one step: wait first, then the 6 or 26 neighbours."""
        if connectivity not in (6, 26):
            raise ValueError(f"connectivity must be 6 or 26, got {connectivity}")
        sx, sy, sz = self.strides
        if connectivity == 6:
            return [0, sx, -sx, sy, -sy, sz, -sz]
        return sorted(self.offsets(1), key=abs)


class _Reservations:
    """Which cells are taken at which step, for the drones planned so far.

    A (step, cell) pair is one integer ``t * n_cells + cell`` (fast to hash).
    """

    def __init__(self, cube: list[int], n_cells: int) -> None:
        self.cube = cube
        self.n_cells = n_cells
        self.taken: set[int] = set()
        self.forever: dict[int, int] = {}  # cell -> first step from which it is taken for good
        self.last_busy: dict[int, int] = {}  # cell -> last step at which it is taken

    def free(self, t: int, key: int) -> bool:
        return (t * self.n_cells + key not in self.taken
                and self.forever.get(key, _NEVER) > t)

    def can_stay(self, t: int, key: int) -> bool:
        """True when nobody needs ``key`` at step ``t`` or later."""
        return self.last_busy.get(key, -1) < t

    def add_path(self, keys: list[int]) -> None:
        for t, k in enumerate(keys):
            for off in self.cube:
                c = k + off
                self.taken.add(t * self.n_cells + c)
                if self.last_busy.get(c, -1) < t:
                    self.last_busy[c] = t
        t_end = len(keys) - 1
        for off in self.cube:
            c = keys[-1] + off
            self.forever[c] = min(self.forever.get(c, _NEVER), t_end)


def _heuristic(grid: _Grid, goal: int, connectivity: int) -> list[int]:
    """Steps from every cell to ``goal`` ignoring the others (Chebyshev for 26-connectivity,
    Manhattan for 6), as a list indexed by cell key."""
    c = np.array(grid.coords, dtype=np.int64)
    d = np.abs(c - np.array(grid.coords[goal]))
    return (d.max(axis=1) if connectivity == 26 else d.sum(axis=1)).tolist()


def _search(grid: _Grid, moves: list[int], res: _Reservations, start: int, goal: int,
            connectivity: int, weight: float, horizon: int, max_expansions: int
            ) -> list[int] | None:
    """Earliest-arrival path (cell key per step) from ``start`` to ``goal``, or None."""
    h = _heuristic(grid, goal, connectivity)
    valid, taken, forever, v = grid.valid, res.taken, res.forever.get, res.n_cells
    # No arrival before the goal is free for good: f >= that step, too (still admissible).
    settle = res.last_busy.get(goal, -1) + 1
    # Ties on f go to the node nearest the goal, then the deepest (largest t): far fewer
    # expansions on grids with many equal-cost paths. A node is the integer t * v + cell.
    heap = [(max(weight * h[start], settle), h[start], 0, start)]
    parent: dict[int, int] = {start: -1}
    expansions = 0
    while heap and expansions < max_expansions:
        _, _, neg_t, k = heapq.heappop(heap)
        t = -neg_t
        expansions += 1
        if k == goal and res.can_stay(t, k):
            path, node = [], t * v + k
            while node >= 0:
                path.append(node % v)
                node = parent[node]
            return path[::-1]
        if t >= horizon:
            continue
        t1 = t + 1
        base = t1 * v
        here = t * v + k
        for off in moves:
            k1 = k + off
            node = base + k1
            if not valid[k1] or node in parent or node in taken or forever(k1, _NEVER) <= t1:
                continue
            parent[node] = here
            heapq.heappush(heap, (max(t1 + weight * h[k1], settle), h[k1], -t1, k1))
    return None


def _too_close(cells: np.ndarray, separation_cells: int) -> tuple[int, int] | None:
    """A pair of cells closer than ``separation_cells`` (Chebyshev), or None."""
    from scipy.spatial import cKDTree

    pairs = cKDTree(cells).query_pairs(separation_cells - 0.5, p=np.inf, output_type="ndarray")
    return None if len(pairs) == 0 else tuple(pairs[0].tolist())


def spread_for_grid(points: np.ndarray, cell_m: float, separation_cells: int,
                    what: str) -> tuple[np.ndarray, float]:
    """``points`` scaled up about their bottom centre until they snap to cells at least
    ``separation_cells`` apart; returns the scaled points and the factor (1.0 when they
    already do).

    A uniform scaling flown by all drones together only ever moves each pair apart, so the
    move from the formation to its spread copy (and back) keeps every original distance.
    """
    centre = np.array([*points[:, :2].mean(axis=0), points[:, 2].min()])
    factor = 1.0
    for _ in range(60):
        spread = points if factor == 1.0 else centre + factor * (points - centre)
        pair = _too_close(np.rint(spread / cell_m).astype(np.int64), separation_cells)
        if pair is None:
            return spread, factor
        factor *= 1.1
    raise ValueError(f"space_time_astar: {what} {pair[0]} and {pair[1]} cannot be placed "
                     f"{separation_cells} grid cells ({cell_m:.2f} m) apart")


def _shortcut(positions: np.ndarray, d_safe_m: float) -> np.ndarray:
    """Drop waypoints greedily: from each kept waypoint, fly straight to the farthest later one
    such that, with every drone flying straight there together, no pair comes within
    ``d_safe_m`` (checked exactly: the relative motion is a straight line). Never worse than
    the grid path, which is kept wherever a shortcut is not safe."""
    k = positions.shape[1]
    within = d_safe_m * (1.0 - 1e-9)  # the grid path itself may touch d_safe exactly
    t01 = np.array([0.0, 1.0])

    def safe(a: int, b: int) -> bool:
        pair = np.stack([positions[:, a], positions[:, b]])
        return len(pairwise_closest_approach(t01, pair, within)) == 0

    keep, i = [0], 0
    while i < k - 1:
        j = i + 1
        while j + 1 < k and safe(i, j + 1):
            j += 1
        keep.append(j)
        i = j
    return positions[:, keep]


def space_time_astar(starts: np.ndarray, goals: np.ndarray, limits: DroneLimits | None = None,
                     *, d_safe_m: float | None = None, cell_m: float | None = None,
                     separation_cells: int = 2, connectivity: int = 26,
                     heuristic_weight: float = 1.0, assignment: str = "min_sum_squares",
                     extra: str = "hold",
                     margin_cells: int = 3, max_steps: int | None = None,
                     max_expansions: int = 200_000, max_restarts: int | None = None,
                     scaling: str = "min_jerk") -> Plan:
    """Plan a transition from ``starts`` (N, 3) to ``goals`` (M, 3) (module docstring).

    ``d_safe_m`` is the distance kept between every pair (default:
    :func:`~planner.trajectories.goals.keep_apart_m`, what the scoring needs). ``cell_m``
    defaults to ``d_safe_m / ((separation_cells - 1) * sqrt(2))`` so that the continuous
    clearance is ``d_safe_m``; snapped starts and goals must then be at least
    ``separation_cells * cell_m`` apart along some axis (1.41 m for 1.0 m, 2.33 m for
    1.64 m), denser formations are spread out first. ``max_steps`` bounds a path's length
    in steps (default: 3x the longest heuristic distance + 50).
    Raises ValueError when no plan is found within ``max_restarts`` restarts (default N).
    """
    if separation_cells < 2:
        raise ValueError(f"separation_cells must be >= 2, got {separation_cells}")
    if heuristic_weight < 1.0:
        raise ValueError(f"heuristic_weight must be >= 1, got {heuristic_weight}")
    limits = limits or DroneLimits()
    d = keep_apart_m(d_safe_m)
    cell = cell_m or d / ((separation_cells - 1) * np.sqrt(2.0))
    goal_of, targets = assign_goals(starts, goals, assignment, extra)
    starts = np.asarray(starts, dtype=np.float64)
    n = len(starts)
    spread_starts, start_factor = spread_for_grid(starts, cell, separation_cells, "starts")
    spread_goals, goal_factor = spread_for_grid(targets, cell, separation_cells, "goals")
    grid = _Grid(np.concatenate([spread_starts, spread_goals]), cell, margin_cells)
    start_cells, goal_cells = grid.cells_of(spread_starts), grid.cells_of(spread_goals)
    start_keys, goal_keys = grid.key(start_cells).tolist(), grid.key(goal_cells).tolist()
    steps_needed = np.abs(goal_cells - start_cells)
    h_max = int((steps_needed.max(axis=1) if connectivity == 26 else steps_needed.sum(axis=1))
                .max(initial=0))
    horizon = max_steps or 3 * h_max + 50
    moves, cube = grid.moves(connectivity), grid.offsets(separation_cells - 1)
    order = list(np.argsort(-np.linalg.norm(targets - starts, axis=1), kind="stable").tolist())
    restarts = 0
    limit = n if max_restarts is None else max_restarts
    while True:
        paths, failed = _plan_in_order(grid, moves, cube, order, start_keys, goal_keys,
                                       connectivity, heuristic_weight, horizon, max_expansions)
        if failed is None:
            break
        restarts += 1
        if restarts > limit:
            raise ValueError(f"space_time_astar: no path for drone {failed} after {limit} "
                             "restarts; try a larger max_steps or margin_cells, or 26-connectivity")
        order.remove(failed)
        order.insert(0, failed)
    length = max(len(p) for p in paths.values())
    keys = np.array([paths[i] + [paths[i][-1]] * (length - len(paths[i])) for i in range(n)])
    grid_pos = grid.centre(keys.reshape(-1)).reshape(n, length, 3)
    positions = np.concatenate([starts[:, None], spread_starts[:, None], grid_pos,
                                spread_goals[:, None], targets[:, None]], axis=1)
    positions = _shortcut(positions, d)
    sep = pairwise_closest_approach(np.arange(positions.shape[1], dtype=np.float64),
                                    positions.transpose(1, 0, 2), d)
    meta = {"goal_of": goal_of.tolist(), "assignment": assignment, "d_safe_m": d,
            "cell_m": cell, "separation_cells": separation_cells, "connectivity": connectivity,
            "heuristic_weight": heuristic_weight, "grid_steps": length - 1,
            "restarts": restarts, "priority": order, "spread_factors": [start_factor,
                                                                         goal_factor],
            "min_separation_m": float(sep.min_separation_m)}
    return from_moves(positions, limits, scaling=scaling, targets=targets, method="astar",
                      meta=meta)


def _plan_in_order(grid: _Grid, moves: list[int], cube: list[int], order: list[int],
                   start_keys: list[int], goal_keys: list[int], connectivity: int,
                   weight: float, horizon: int, max_expansions: int
                   ) -> tuple[dict[int, list[int]], int | None]:
    """Plan drones in ``order``; returns the paths and the first drone that failed (or None)."""
    res = _Reservations(cube, len(grid.valid))
    paths: dict[int, list[int]] = {}
    for i in order:
        path = _search(grid, moves, res, start_keys[i], goal_keys[i], connectivity, weight,
                       horizon, max_expansions)
        if path is None:
            return paths, i
        res.add_path(path)
        paths[i] = path
    return paths, None
