"""CAPT: concurrent assignment and planning of trajectories (Turpin, Michael & Kumar, IJRR 2014).

Every drone flies a straight line from its start to its assigned goal; all start and arrive
together, with one shared smooth time scaling (minimum-jerk or 7th order), so
``p_i(t) = (1 - s(t)) x_i + s(t) g_i``. With the min-sum-of-squares assignment the paper's
Theorem 3.3 holds: if the start positions are pairwise more than ``2*sqrt(2)*R`` apart and so
are the goals, no two drones ever come closer than ``2R``.

CAPT keeps whatever its sets allow; given a distance to keep (``d_safe_m``) it checks its exact
closest approach (:func:`~planner.trajectories.plan.closest_approach`) and refuses a plan that
comes closer, naming the spacing the formations would need.
"""

from __future__ import annotations

import numpy as np

from planner.limits import DroneLimits
from planner.nearest import closest_pair
from planner.trajectories.goals import assign_goals
from planner.trajectories.plan import Plan, from_moves
from planner.trajectories.shortfall import check_separation

#: Spread formations this much wider than Theorem 3.3 needs, so that a flown show (which
#: tracks the plan within centimetres) still keeps the distance.
SPREAD_MARGIN = 1.03


def capt_clearance_m(starts: np.ndarray, goals: np.ndarray) -> float:
    """The separation ``2R`` CAPT guarantees for these sets: ``min spacing / sqrt(2)``.

    Theorem 3.3 needs both sets spaced more than ``2*sqrt(2)*R``; the largest such ``R`` gives
    this bound (metres). ``inf`` for a single drone.
    """
    spacing = min(closest_pair(starts)[0], closest_pair(goals)[0])
    return spacing / np.sqrt(2.0)


def capt_spacing_m(d_safe_m: float) -> float:
    """The spacing of both sets (m, rounded up to the centimetre) for which CAPT keeps
    ``d_safe_m``: ``sqrt(2) * d_safe_m`` (Theorem 3.3)."""
    return float(np.ceil(np.sqrt(2.0) * d_safe_m * 100.0) / 100.0)


def straight_synchronized(starts: np.ndarray, goals: np.ndarray,
                          limits: DroneLimits | None = None, *, d_safe_m: float | None = None,
                          assignment: str = "min_sum_squares", extra: str = "hold",
                          scaling: str = "min_jerk", t0_s: float = 0.0) -> Plan:
    """Plan a CAPT transition from ``starts`` (N, 3) to the goal set ``goals`` (M, 3).

    The duration is the shortest that keeps every drone within ``limits`` (speed per axis and
    acceleration, for the chosen ``scaling``). Drones without a goal (M < N) hold still, or
    land below their start with ``extra="land"``.
    ``d_safe_m`` None keeps what the sets allow; a distance (m) makes it a requirement:
    :class:`~planner.trajectories.shortfall.SeparationShortfall` when the plan's exact closest
    approach is below it, advising the formation spacing that would do (:func:`capt_spacing_m`).
    ``meta`` records the assignment (``goal_of``), the exact ``min_separation_m`` and the
    guaranteed clearance.
    """
    limits = limits or DroneLimits()
    goal_of, targets = assign_goals(starts, goals, assignment, extra)
    starts = np.asarray(starts, dtype=np.float64)
    positions = np.stack([starts, targets], axis=1)
    meta = {"goal_of": goal_of.tolist(), "assignment": assignment, "scaling": scaling}
    clearance = capt_clearance_m(starts, targets)
    if assignment == "min_sum_squares" and np.isfinite(clearance):
        meta["guaranteed_clearance_m"] = clearance
    plan = from_moves(positions, limits, scaling=scaling, t0_s=t0_s, targets=targets,
                      method="capt", meta=meta)
    check_separation(plan, d_safe_m, f"space both formations at least "
                     f"{capt_spacing_m(d_safe_m or 0.0):.2f} m apart (showlab formation "
                     "--spacing), or use method 'auto' or 'staged'")
    return plan


def spread_about_base(points: np.ndarray, spacing_m: float) -> tuple[np.ndarray, float]:
    """``points`` (N, 3) scaled about their bottom centre (mean x, y; lowest z) so that the
    closest pair is at least ``spacing_m`` apart; returns the points and the factor (1.0 when
    they already are). Nobody goes lower than the lowest point.

    A uniform scaling flown by every drone together with one shared time scaling only ever
    moves each pair apart (their offset grows by ``1 + s (factor - 1)``), so flying from the
    formation to its spread copy, or back, keeps every pair at least as far apart as in the
    formation.
    """
    factor = max(1.0, spacing_m / closest_pair(points)[0]) if len(points) > 1 else 1.0
    centre = np.array([*points[:, :2].mean(axis=0), points[:, 2].min()])
    return centre + factor * (points - centre), float(factor)


def spread_synchronized(starts: np.ndarray, goals: np.ndarray,
                        limits: DroneLimits | None = None, *, d_safe_m: float,
                        assignment: str = "min_sum_squares", extra: str = "hold",
                        scaling: str = "min_jerk") -> Plan:
    """CAPT between spread copies: every drone flies together in three straight segments —
    the starts spread out about their base, CAPT to the spread goals, the goals gathered in.

    Each set is spread just enough (``sqrt(2) * d_safe_m`` times :data:`SPREAD_MARGIN`) for
    Theorem 3.3 to guarantee ``d_safe_m`` in the middle segment; spreading and gathering keep
    the formations' own spacing, so when both sets are at least ``d_safe_m`` apart the plan
    keeps ``d_safe_m`` throughout (checked exactly: SeparationShortfall otherwise). Used by ``auto``
    when plain CAPT comes too close; ``meta["spread_factors"]`` gives both factors.
    """
    limits = limits or DroneLimits()
    starts = np.asarray(starts, dtype=np.float64)
    goals = np.asarray(goals, dtype=np.float64)
    need = np.sqrt(2.0) * d_safe_m * SPREAD_MARGIN
    wide_starts, f_start = spread_about_base(starts, need)
    wide_goals, f_goal = spread_about_base(goals, need)
    goal_of, wide_targets = assign_goals(wide_starts, wide_goals, assignment, extra)
    held = goal_of < 0
    targets = np.where(held[:, None], wide_targets, goals[np.maximum(goal_of, 0)])
    if held.any():  # drones without a goal come back below or to their start, as extra says
        targets[held] = starts[held] if extra == "hold" else np.c_[starts[held, :2],
                                                                   np.zeros(held.sum())]
    positions = np.stack([starts, wide_starts, wide_targets, targets], axis=1)
    meta = {"goal_of": goal_of.tolist(), "assignment": assignment, "scaling": scaling,
            "spread_factors": [f_start, f_goal]}
    plan = from_moves(positions, limits, scaling=scaling, targets=targets, method="spread",
                      meta=meta)
    check_separation(plan, d_safe_m,
                     f"are both formations at least {d_safe_m:.2f} m apart?")
    return plan
