"""A plan that comes closer than the distance it must keep: the one refusal every checked
method (capt, spread, genetic) raises, as data that a caller such as ``auto`` reads."""

from __future__ import annotations

import math

from planner.trajectories.plan import Plan, closest_approach


class SeparationShortfall(ValueError):
    """``method``'s plan brings drones ``pair`` to ``kept_m`` (m), below the ``needed_m`` (m)
    it must keep; ``advice`` says what to change ("" for none).

    ``str()`` is :attr:`reason`, then the advice: ``"capt: drones 2 and 6 come 1.414 m apart,
    but the plan must keep 1.644 m; space both formations ..."``.
    """

    def __init__(self, method: str, pair: tuple[int, int], kept_m: float, needed_m: float,
                 advice: str = "") -> None:
        self.method, self.pair, self.kept_m, self.needed_m = method, pair, kept_m, needed_m
        self.advice = advice
        super().__init__("; ".join(part for part in (self.reason, advice) if part))

    @property
    def reason(self) -> str:
        """What went wrong, without the advice."""
        return (f"{self.method}: drones {self.pair[0]} and {self.pair[1]} come "
                f"{self.kept_m:.3f} m apart, but the plan must keep {self.needed_m:.3f} m")


def check_separation(plan: Plan, d_safe_m: float | None, advice: str = "") -> float:
    """The plan's exact closest approach (m), recorded as ``meta["min_separation_m"]`` when
    finite (two drones or more); :class:`SeparationShortfall` (naming ``plan.method`` and
    ``advice``) when it is below ``d_safe_m`` (None: no requirement)."""
    kept, pair = closest_approach(plan)
    if d_safe_m is not None and kept < d_safe_m:
        raise SeparationShortfall(plan.method, pair, kept, d_safe_m, advice)
    if math.isfinite(kept):
        plan.meta["min_separation_m"] = kept
    return kept
