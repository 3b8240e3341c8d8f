"""The show's figures the viewer displays, taken from the planner's report (never recomputed here).

:class:`ShowFigures` is the viewer's read-only digest of a :mod:`planner.report` report: the
hotspot list (closest approach of each risky pair), the minimum-separation timeline, max P_coll
and makespan, plus the candidate pairs for proximity lines (every pair whose continuous closest
approach comes within the warning distance, from :mod:`planner.collision`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from planner.limits import ScoringParams
from planner.recording import Recording


@dataclass(frozen=True)
class Hotspot:
    """One risky pair at its closest approach: drones, time (s), place (m) and distance (m)."""

    i: int
    j: int
    t_s: float
    place_m: tuple[float, float, float]
    d_min_m: float

    def describe(self) -> str:
        return (f"drones {self.i} and {self.j}: {self.d_min_m:.2f} m apart at "
                f"t = {self.t_s:.2f} s")


@dataclass(frozen=True)
class ShowFigures:
    """What the panel and the hotspot markers show for one recording."""

    hotspots: tuple[Hotspot, ...]
    timeline_t_s: np.ndarray  # (K,) seconds
    timeline_min_separation_m: np.ndarray  # (K,) metres, minimum over pairs at each time
    max_p_coll: float | None
    makespan_m: float | None
    candidate_pairs: np.ndarray  # (M, 2) int64 pairs that come within the warning distance

    def min_separation_at(self, t_s: float) -> float:
        """The timeline's minimum separation at the last timeline sample at or before ``t_s``."""
        if self.timeline_t_s.size == 0:
            return float("inf")
        k = int(np.searchsorted(self.timeline_t_s, t_s, side="right")) - 1
        return float(self.timeline_min_separation_m[min(max(k, 0), self.timeline_t_s.size - 1)])


def _hotspot(h: Any) -> Hotspot:
    return Hotspot(int(h.i), int(h.j), float(h.t_s),
                   tuple(float(v) for v in np.asarray(h.place_m, dtype=np.float64)),
                   float(h.d_min_m))


def figures_from_report(recording: Recording, report: Any, params: ScoringParams) -> ShowFigures:
    """Digest a :class:`planner.report.Report` for ``recording`` (scored with ``params``)."""
    from planner.collision import pairwise_closest_approach

    approaches = pairwise_closest_approach(recording.t, recording.pos,
                                           within_m=params.warning_distance_m)
    pairs = np.stack([np.asarray(approaches.i), np.asarray(approaches.j)], axis=1)
    timeline = report.timeline
    return ShowFigures(
        hotspots=tuple(sorted((_hotspot(h) for h in report.hotspots), key=lambda h: h.t_s)),
        timeline_t_s=np.asarray(timeline.t_s, dtype=np.float64),
        timeline_min_separation_m=np.asarray(timeline.min_separation_m, dtype=np.float64),
        max_p_coll=float(report.max_p_coll),
        makespan_m=float(report.makespan_m),
        candidate_pairs=pairs.astype(np.int64).reshape(-1, 2),
    )


def score(recording: Recording, params: ScoringParams) -> ShowFigures:
    """Score ``recording`` with the planner's report and digest it for the viewer."""
    from planner.report import build_report

    return figures_from_report(recording, build_report(recording, params), params)
