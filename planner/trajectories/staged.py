"""Staged transitions: drones move in groups, one group at a time, and detour over the top
when no order of groups works. Crossings are avoided by time (groups) and by height (parking).

Strategy (every drone flies straight lines with the shared smooth scaling; ``d`` = ``d_safe_m``):

1. **Precedence.** While drone ``i`` flies from its start to its goal the drones of other
   groups hold — at their start if they move later, at their goal if earlier. If ``i``'s line
   passes within ``d`` of drone ``j``'s start, ``j`` must go first; within ``d`` of ``j``'s goal,
   ``i`` must go first. These constraints form a directed graph.
2. **Parking.** Drones on a cycle of that graph (they block each other in every order) climb
   vertically to parking levels above everything (``2d`` above the highest start or goal,
   ``d`` apart; parked drones whose crossings would interfere get different levels), cross on
   their levels and descend onto their goals after everybody else has arrived.
3. **Groups.** The others are taken in topological order; each goes into the earliest group
   after all its predecessors in which no member's synchronized straight move comes within
   ``d`` of its own (a greedy colouring of the conflict graph).

Each group is one segment of the plan, as short as the drone limits allow. Every check is
exact (straight synchronized moves, closest approach in closed form), so the plan keeps every
pair at least ``d`` apart whenever starts and goals are; when a parking move itself is blocked
(e.g. a drone stacked above one that must park) a ValueError says so.
"""

from __future__ import annotations

from collections import deque

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from planner.collision import pairwise_closest_approach
from planner.limits import DroneLimits
from planner.trajectories.goals import assign_goals, keep_apart_m
from planner.trajectories.plan import Plan, from_moves

#: Parking levels are this many times d_safe apart.
_LEVEL_SPACING = 1.01


def segment_point_pairs(p0: np.ndarray, p1: np.ndarray, points: np.ndarray,
                        radius_m: float) -> tuple[np.ndarray, np.ndarray]:
    """Pairs ``(s, q)`` where point ``points[q]`` is closer than ``radius_m`` to the segment
    ``p0[s] -> p1[s]`` (metres). A KD-tree over the points keeps it far below O(n m)."""
    if len(points) == 0 or len(p0) == 0:
        return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64)
    mid, half = (p0 + p1) / 2.0, np.linalg.norm(p1 - p0, axis=1) / 2.0
    found = cKDTree(points).query_ball_point(mid, r=half + radius_m)
    counts = np.fromiter((len(f) for f in found), dtype=np.int64, count=len(found))
    seg = np.repeat(np.arange(len(p0)), counts)
    pt = np.concatenate([np.asarray(f, dtype=np.int64) for f in found]) if counts.sum() else seg
    d = p1[seg] - p0[seg]
    length2 = np.einsum("ij,ij->i", d, d)
    u = np.divide(np.einsum("ij,ij->i", points[pt] - p0[seg], d), length2,
                  out=np.zeros(len(seg)), where=length2 > 0)
    closest = p0[seg] + np.clip(u, 0.0, 1.0)[:, None] * d
    near = np.linalg.norm(points[pt] - closest, axis=1) < radius_m
    return seg[near], pt[near]


def move_conflicts(p0: np.ndarray, p1: np.ndarray, radius_m: float
                   ) -> tuple[np.ndarray, np.ndarray]:
    """Pairs ``(i, j)`` whose synchronized straight moves come closer than ``radius_m``."""
    if len(p0) < 2:
        return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64)
    found = pairwise_closest_approach(np.array([0.0, 1.0]), np.stack([p0, p1]), radius_m)
    return found.i.astype(np.int64), found.j.astype(np.int64)


def _precedence(p0: np.ndarray, p1: np.ndarray, radius_m: float
                ) -> tuple[np.ndarray, np.ndarray]:
    """Edges ``before -> after`` of step 1 of the module docstring."""
    seg, pt = segment_point_pairs(p0, p1, p0, radius_m)
    other = seg != pt
    before_s, after_s = pt[other], seg[other]  # i's line near j's start: j first
    seg, pt = segment_point_pairs(p0, p1, p1, radius_m)
    other = seg != pt
    return (np.concatenate([before_s, seg[other]]),  # i's line near j's goal: i first
            np.concatenate([after_s, pt[other]]))


def _cyclic(n: int, before: np.ndarray, after: np.ndarray) -> np.ndarray:
    """(n,) bool: drones on a cycle of the precedence graph."""
    graph = coo_matrix((np.ones(len(before)), (before, after)), shape=(n, n)).tocsr()
    _, label = connected_components(graph, directed=True, connection="strong")
    return np.bincount(label, minlength=n)[label] > 1


def schedule(p0: np.ndarray, p1: np.ndarray, radius_m: float, what: str) -> np.ndarray:
    """Group index (n,) for moves ``p0 -> p1`` (step 3); ValueError if they block each other
    in every order (``what`` names the moves in the message)."""
    n = len(p0)
    before, after = _precedence(p0, p1, radius_m)
    cyclic = _cyclic(n, before, after)
    if cyclic.any():
        ids = np.flatnonzero(cyclic)[:6].tolist()
        raise ValueError(f"staged: the {what} of drones {ids} block each other in every order; "
                         "try method='astar' or spread the formations further apart")
    ci, cj = move_conflicts(p0, p1, radius_m)
    conflicts: list[list[int]] = [[] for _ in range(n)]
    for a, b in zip(ci.tolist(), cj.tolist(), strict=True):
        conflicts[a].append(b)
        conflicts[b].append(a)
    successors: list[list[int]] = [[] for _ in range(n)]
    indegree = np.zeros(n, dtype=np.int64)
    for a, b in zip(before.tolist(), after.tolist(), strict=True):
        successors[a].append(b)
        indegree[b] += 1
    group = np.full(n, -1, dtype=np.int64)
    earliest = np.zeros(n, dtype=np.int64)
    ready = deque(np.flatnonzero(indegree == 0).tolist())
    while ready:
        i = ready.popleft()
        taken = {int(group[c]) for c in conflicts[i] if group[c] >= 0}
        g = int(earliest[i])
        while g in taken:
            g += 1
        group[i] = g
        for s in successors[i]:
            earliest[s] = max(earliest[s], g + 1)
            indegree[s] -= 1
            if indegree[s] == 0:
                ready.append(s)
    return group


def _grouped_waypoints(p0: np.ndarray, p1: np.ndarray, group: np.ndarray) -> np.ndarray:
    """(n, G + 1, 3): everybody at ``p0``, then group 0 moved, group 1 moved, ..."""
    n_groups = int(group.max()) + 1 if len(group) else 0
    moved = group[:, None] < np.arange(n_groups + 1)[None, :]  # (n, G+1)
    return np.where(moved[:, :, None], p1[:, None, :], p0[:, None, :])


def staged(starts: np.ndarray, goals: np.ndarray, limits: DroneLimits | None = None, *,
           d_safe_m: float | None = None, assignment: str = "min_sum_squares",
           extra: str = "hold",
           scaling: str = "min_jerk") -> Plan:
    """Plan a staged transition (module docstring) from ``starts`` (N, 3) to ``goals`` (M, 3).

    ``d_safe_m`` is the distance kept between every pair (default:
    :func:`~planner.trajectories.goals.keep_apart_m`, what the scoring needs). ``meta`` records
    the assignment (``goal_of``), the group of each drone (``group``, -1 for parked drones),
    the parked drones and the plan's exact minimum separation.
    """
    limits = limits or DroneLimits()
    d = keep_apart_m(d_safe_m)
    goal_of, targets = assign_goals(starts, goals, assignment, extra)
    starts = np.asarray(starts, dtype=np.float64)
    n = len(starts)
    before, after = _precedence(starts, targets, d)
    parked = _cyclic(n, before, after)
    regular = np.flatnonzero(~parked)
    z_park = _parking_altitudes(starts, targets, parked, d)
    lift_to = np.where(parked[:, None], np.c_[starts[:, :2], z_park], starts)
    over_goal = np.where(parked[:, None], np.c_[targets[:, :2], z_park], starts)
    phases = [
        (starts, lift_to, parked, "parking climbs"),
        (lift_to, over_goal, parked, "crossings at the parking altitude"),
        (over_goal, np.where(parked[:, None], over_goal, targets), ~parked, "moves"),
        (np.where(parked[:, None], over_goal, targets), targets, parked, "parking descents"),
    ]
    waypoints = [starts[:, None, :]]
    group = np.full(n, -1, dtype=np.int64)
    for p0, p1, movers, what in phases:
        ids = np.flatnonzero(movers & np.any(p0 != p1, axis=1))
        if ids.size == 0:
            continue
        fixed = np.flatnonzero(~np.isin(np.arange(n), ids))
        _check_static(p0[ids], p1[ids], p0[fixed], d, ids, fixed, what)
        g = schedule(p0[ids], p1[ids], d, what)
        if what == "moves":
            group[ids] = g
        full = np.repeat(p0[:, None, :], int(g.max()) + 2, axis=1)
        full[ids] = _grouped_waypoints(p0[ids], p1[ids], g)
        waypoints.append(full[:, 1:])
    positions = np.concatenate(waypoints, axis=1)
    sep = pairwise_closest_approach(np.arange(positions.shape[1], dtype=np.float64),
                                    positions.transpose(1, 0, 2), d)
    meta = {"goal_of": goal_of.tolist(), "assignment": assignment, "d_safe_m": d,
            "group": group.tolist(), "parked": np.flatnonzero(parked).tolist(),
            "min_separation_m": float(sep.min_separation_m), "regular": int(regular.size)}
    return from_moves(positions, limits, scaling=scaling, targets=targets, method="staged",
                      meta=meta)


def _parking_altitudes(starts: np.ndarray, targets: np.ndarray, parked: np.ndarray,
                       d_safe_m: float) -> np.ndarray:
    """(N,) parking altitude of each drone (metres; only parked ones are used).

    Levels are a little more than ``d_safe_m`` apart (so rounding never brings two levels
    within it), the lowest ``2 * d_safe_m`` above every start and goal.
    Parked drones whose crossings (at one altitude) would come within ``d_safe_m`` of each
    other or of each other's hover points get different levels: a greedy colouring of that
    conflict graph, lowest goals first.
    """
    base = max(starts[:, 2].max(), targets[:, 2].max()) + 2.0 * d_safe_m
    ids = np.flatnonzero(parked)
    level = np.zeros(len(starts))
    if ids.size == 0:
        return level + base
    flat0 = np.c_[starts[ids, :2], np.full(ids.size, base)]
    flat1 = np.c_[targets[ids, :2], np.full(ids.size, base)]
    ci, cj = move_conflicts(flat0, flat1, d_safe_m)
    at_start, near_start = segment_point_pairs(flat0, flat1, flat0, d_safe_m)
    at_goal, near_goal = segment_point_pairs(flat0, flat1, flat1, d_safe_m)
    ci, cj = np.concatenate([ci, at_start, at_goal]), np.concatenate([cj, near_start, near_goal])
    neighbours: list[set[int]] = [set() for _ in ids]
    for a, b in zip(ci.tolist(), cj.tolist(), strict=True):
        if a == b:
            continue
        neighbours[a].add(b)
        neighbours[b].add(a)
    colour = np.full(ids.size, -1)
    for a in np.argsort(targets[ids, 2], kind="stable").tolist():
        used = {int(colour[b]) for b in neighbours[a]}
        colour[a] = next(c for c in range(ids.size + 1) if c not in used)
    level[ids] = colour
    return base + _LEVEL_SPACING * d_safe_m * level


def _check_static(p0: np.ndarray, p1: np.ndarray, fixed_points: np.ndarray, radius_m: float,
                  ids: np.ndarray, fixed: np.ndarray, what: str) -> None:
    """ValueError when a move passes within ``radius_m`` of a drone that is not moving then."""
    seg, pt = segment_point_pairs(p0, p1, fixed_points, radius_m)
    if seg.size:
        raise ValueError(f"staged: the {what} of drone {int(ids[seg[0]])} pass within "
                         f"{radius_m:g} m of drone {int(fixed[pt[0]])}, which waits there; "
                         "try method='astar'")
