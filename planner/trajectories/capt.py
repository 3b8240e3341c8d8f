"""CAPT: concurrent assignment and planning of trajectories (Turpin, Michael & Kumar, IJRR 2014).

Every drone flies a straight line from its start to its assigned goal; all start and arrive
together, with one shared smooth time scaling (minimum-jerk or 7th order), so
``p_i(t) = (1 - s(t)) x_i + s(t) g_i``. With the min-sum-of-squares assignment the paper's
Theorem 3.3 holds: if the start positions are pairwise more than ``2*sqrt(2)*R`` apart and so
are the goals, no two drones ever come closer than ``2R``.
"""

from __future__ import annotations

import numpy as np

from planner.limits import DroneLimits
from planner.trajectories.goals import assign_goals
from planner.trajectories.plan import Plan, from_moves


def capt_clearance_m(starts: np.ndarray, goals: np.ndarray) -> float:
    """The separation ``2R`` CAPT guarantees for these sets: ``min spacing / sqrt(2)``.

    Theorem 3.3 needs both sets spaced more than ``2*sqrt(2)*R``; the largest such ``R`` gives
    this bound (metres). ``inf`` for a single drone.
    """
    spacing = min(_min_spacing(starts), _min_spacing(goals))
    return spacing / np.sqrt(2.0)


def _min_spacing(points: np.ndarray) -> float:
    from scipy.spatial import cKDTree

    if points.shape[0] < 2:
        return float("inf")
    d, _ = cKDTree(points).query(points, k=2)
    return float(d[:, 1].min())


def straight_synchronized(starts: np.ndarray, goals: np.ndarray,
                          limits: DroneLimits | None = None, *,
                          assignment: str = "min_sum_squares", extra: str = "hold",
                          scaling: str = "min_jerk", t0_s: float = 0.0) -> Plan:
    """Plan a CAPT transition from ``starts`` (N, 3) to the goal set ``goals`` (M, 3).

    The duration is the shortest that keeps every drone within ``limits`` (speed per axis and
    acceleration, for the chosen ``scaling``). Drones without a goal (M < N) hold still, or
    land below their start with ``extra="land"``.
    ``meta`` records the assignment (``goal_of``) and the guaranteed clearance.
    """
    limits = limits or DroneLimits()
    goal_of, targets = assign_goals(starts, goals, assignment, extra)
    starts = np.asarray(starts, dtype=np.float64)
    positions = np.stack([starts, targets], axis=1)
    meta = {"goal_of": goal_of.tolist(), "assignment": assignment, "scaling": scaling}
    clearance = capt_clearance_m(starts, targets)
    if assignment == "min_sum_squares" and np.isfinite(clearance):
        meta["guaranteed_clearance_m"] = clearance
    return from_moves(positions, limits, scaling=scaling, t0_s=t0_s, targets=targets,
                      method="capt", meta=meta)
