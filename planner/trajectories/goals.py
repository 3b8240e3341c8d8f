"""Choosing which goal each drone flies to, shared by every transition method."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from planner import assignment
from planner.limits import ScoringParams
from planner.risk import required_separation_m

#: Assignment rules by name (see :mod:`planner.assignment`).
ASSIGNERS: dict[str, Callable] = {
    "min_sum_squares": assignment.min_sum_squares,
    "bottleneck": assignment.bottleneck,
    "greedy": assignment.greedy,
}


def assign_goals(starts: np.ndarray, goals: np.ndarray, rule: str = "min_sum_squares",
                 extra: str = "hold") -> tuple[np.ndarray, np.ndarray]:
    """``(goal_of (N,) int, targets (N, 3))``: drone ``i`` flies to ``goals[goal_of[i]]``.

    ``rule`` names an assignment of :mod:`planner.assignment`, or ``"given"`` to keep the order
    (drone i to goal i). A drone left without a goal (fewer goals than drones) gets
    ``goal_of = -1`` and, as ``extra`` says, holds at its start (``"hold"``) or lands below it
    (``"land"``).
    """
    starts = assignment.as_points("starts", starts)
    goals = assignment.as_points("goals", goals)
    if rule == "given":
        if goals.shape[0] < starts.shape[0]:
            raise ValueError(f"'given' assignment needs a goal per drone: {starts.shape[0]} "
                             f"drones, {goals.shape[0]} goals")
        goal_of = np.arange(starts.shape[0])
        return goal_of, goals[goal_of]
    if rule not in ASSIGNERS:
        raise ValueError(f"unknown assignment {rule!r}; choose one of "
                         f"{', '.join([*ASSIGNERS, 'given'])}")
    result = ASSIGNERS[rule](starts, goals, extra=extra)
    return np.asarray(result.goal_of, dtype=np.int64), result.targets(starts, goals)


def keep_apart_m(d_safe_m: float | None, params: ScoringParams | None = None) -> float:
    """The distance a method keeps between every pair of drones (metres).

    ``d_safe_m`` when given; otherwise the separation the scoring needs for the seed
    P_coll to stay below epsilon, ``required_separation_m(params)`` (about 1.64 m with the
    default ScoringParams: d_safe 1.0 m plus the Gaussian margin).
    """
    if d_safe_m is not None:
        if not d_safe_m > 0:
            raise ValueError(f"d_safe_m must be > 0 m, got {d_safe_m}")
        return float(d_safe_m)
    return required_separation_m(params or ScoringParams())
