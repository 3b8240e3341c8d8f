"""One entry point for every transition method, by name (what ``plan_show`` and the CLI call)."""

from __future__ import annotations

from typing import Any

import numpy as np

from planner.limits import DroneLimits
from planner.trajectories.astar import space_time_astar
from planner.trajectories.capt import straight_synchronized
from planner.trajectories.genetic import genetic
from planner.trajectories.plan import Plan
from planner.trajectories.staged import staged

#: Method names accepted by :func:`plan_transition` and ``showlab plan --method``.
METHODS = ("capt", "staged", "astar", "genetic")


def plan_transition(method: str, starts: np.ndarray, goals: np.ndarray,
                    limits: DroneLimits | None = None, d_safe_m: float | None = None,
                    **options: Any) -> Plan:
    """Plan the move from ``starts`` (N, 3) to the goal set ``goals`` (M, 3) with ``method``.

    ``d_safe_m`` (the distance to keep; default what the scoring needs) goes to the methods
    that plan for a safe distance (all but ``capt``, whose clearance follows from the spacing
    of the sets); ``options`` go to the method's function
    (e.g. ``seed`` for genetic, ``cell_m`` for astar). Every method records the assignment as
    ``plan.meta["goal_of"]``.
    """
    if method == "capt":
        return straight_synchronized(starts, goals, limits, **options)
    if method == "staged":
        return staged(starts, goals, limits, d_safe_m=d_safe_m, **options)
    if method == "astar":
        return space_time_astar(starts, goals, limits, d_safe_m=d_safe_m, **options)
    if method == "genetic":
        return genetic(starts, goals, limits, d_safe_m=d_safe_m, **options).plan
    raise ValueError(f"unknown planning method {method!r}; choose one of {', '.join(METHODS)}")
