"""One entry point for every transition method, by name (what ``plan_show`` and the CLI call).

``auto`` (the default everywhere) picks for the caller: CAPT when its exact closest approach
keeps the required distance (fastest, and every drone flies together), else the quicker of
``spread`` (CAPT between copies of both formations spread out just enough for CAPT's guarantee,
still every drone together) and ``staged`` (groups take turns). Both keep the distance by
construction whenever the starts and goals are that far apart. The plan's
``meta["chosen_because"]`` says which and why.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from planner.limits import DroneLimits
from planner.trajectories.astar import space_time_astar
from planner.trajectories.capt import spread_synchronized, straight_synchronized
from planner.trajectories.genetic import genetic
from planner.trajectories.goals import keep_apart_m
from planner.trajectories.plan import Plan
from planner.trajectories.shortfall import SeparationShortfall, check_separation
from planner.trajectories.staged import staged

#: Method names accepted by :func:`plan_transition` and ``showlab plan --method``.
METHODS = ("auto", "capt", "staged", "astar", "genetic")
#: Options only some methods take (the others are not given them).
_ONLY_FOR = {"seed": "genetic", "generations": "genetic", "population": "genetic",
             "cell_m": "astar"}


def auto(starts: np.ndarray, goals: np.ndarray, limits: DroneLimits | None = None, *,
         d_safe_m: float, **options: Any) -> Plan:
    """CAPT if it keeps ``d_safe_m`` (m) between every pair; else the quicker of ``spread``
    (CAPT between spread copies, every drone still flying together) and ``staged``; see the
    module docstring. ``options`` (``assignment``, ``extra``, ``scaling``) go to each;
    ValueError naming every method's reason when none keeps ``d_safe_m``. CAPT's refusal
    (:class:`~planner.trajectories.shortfall.SeparationShortfall`) is read for its reason,
    without its advice; any other error of CAPT's (bad options) is the caller's to see."""
    try:
        plan = straight_synchronized(starts, goals, limits, d_safe_m=d_safe_m, **options)
        plan.meta["chosen_because"] = (f"capt keeps {plan.meta['min_separation_m']:.3f} m >= "
                                       f"{d_safe_m:.3f} m"
                                       if "min_separation_m" in plan.meta else "one drone")
        return plan
    except SeparationShortfall as exc:
        capt_refused = exc.reason
    made, refusals = [], [capt_refused]
    for method in (spread_synchronized, staged):
        try:
            made.append(method(starts, goals, limits, d_safe_m=d_safe_m, **options))
        except ValueError as exc:
            refusals.append(str(exc))
    if not made:
        raise ValueError("auto: no method keeps the distance: " + "; ".join(refusals))
    plan = min(made, key=lambda p: p.duration_s)
    plan.meta["chosen_because"] = (f"{capt_refused}; {plan.method} keeps "
                                   f"{plan.meta['min_separation_m']:.3f} m in "
                                   f"{plan.duration_s:.1f} s"
                                   + "".join(f", {p.method} would take {p.duration_s:.1f} s"
                                             for p in made if p is not plan))
    return plan


def check_method(name: str) -> None:
    """ValueError naming the choices unless ``name`` is one of :data:`METHODS`."""
    if name not in METHODS:
        raise ValueError(f"unknown planning method {name!r}; choose one of {', '.join(METHODS)}")


def plan_transition(method: str, starts: np.ndarray, goals: np.ndarray,
                    limits: DroneLimits | None = None, d_safe_m: float | None = None,
                    **options: Any) -> Plan:
    """Plan the move from ``starts`` (N, 3) to the goal set ``goals`` (M, 3) with ``method``.

    Every method keeps ``d_safe_m`` (m; default what the scoring needs,
    :func:`~planner.trajectories.goals.keep_apart_m`, about 1.64 m) between every pair or
    refuses with a ValueError saying what to change (``capt`` checks its exact result; the
    ``genetic`` method only penalises coming closer, so its result is checked exactly; both
    refuse with a :class:`~planner.trajectories.shortfall.SeparationShortfall`).
    ``options`` go to the method's function (e.g. ``seed`` for genetic, ``cell_m`` for astar;
    given to another method they are ignored). Every method records the assignment as
    ``plan.meta["goal_of"]``.
    """
    check_method(method)
    keep = keep_apart_m(d_safe_m)
    options = {k: v for k, v in options.items() if _ONLY_FOR.get(k, method) == method}
    if method == "auto":
        return auto(starts, goals, limits, d_safe_m=keep, **options)
    if method == "capt":
        return straight_synchronized(starts, goals, limits, d_safe_m=keep, **options)
    if method == "staged":
        return staged(starts, goals, limits, d_safe_m=keep, **options)
    if method == "astar":
        return space_time_astar(starts, goals, limits, d_safe_m=keep, **options)
    plan = genetic(starts, goals, limits, d_safe_m=keep, **options).plan
    check_separation(plan, keep, "give it more generations or a larger population, or use "
                     "method 'auto' or 'staged'")
    return plan
