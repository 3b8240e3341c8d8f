"""The show's figures the viewer displays, taken from the planner's report (never recomputed here).

:class:`ShowFigures` is the viewer's read-only digest of a :mod:`planner.report` report: the
hotspot list (closest approach of each pair below the warning distance), the
minimum-separation timeline, max P_coll and makespan (the longest flight), plus the candidate
pairs for proximity lines (every pair whose continuous closest approach comes within the
warning distance).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from planner.collision import closest_approach
from planner.limits import ScoringParams
from planner.recording import Recording
from planner.report import HotspotModel, ObstacleHotspotModel, Report, build_report


@dataclass(frozen=True)
class ShowFigures:
    """What the panel and the hotspot markers show for one recording."""

    hotspots: tuple[HotspotModel, ...]  # the report's, in the report's order (by severity)
    timeline_t_s: np.ndarray  # (K,) seconds
    timeline_min_separation_m: np.ndarray  # (K,) metres, minimum over pairs at each time
    max_p_coll: float | None
    makespan_m: float | None
    candidate_pairs: np.ndarray  # (M, 2) int64 pairs that come within the warning distance
    obstacle_hotspots: tuple[ObstacleHotspotModel, ...] = ()  # the report's, closest first

    def min_separation_at(self, t_s: float) -> float:
        """The timeline's minimum separation at the last timeline sample at or before ``t_s``."""
        if self.timeline_t_s.size == 0:
            return float("inf")
        k = int(np.searchsorted(self.timeline_t_s, t_s, side="right")) - 1
        return float(self.timeline_min_separation_m[min(max(k, 0), self.timeline_t_s.size - 1)])


def figures_from_report(recording: Recording, report: Report,
                        params: ScoringParams) -> ShowFigures:
    """Digest a :class:`planner.report.Report` of ``recording`` (scored with ``params``).

    The hotspots stay in the report's order (the report ranks them by severity), so the
    viewer's "next ▶" visits the worst first, as the report lists them.

    The proximity-line candidates are the report's hotspot pairs when the report lists all of
    them; otherwise (a show with more than ``MAX_HOTSPOTS`` close pairs) the continuous closest
    approach is run once more to find every pair that comes within the warning distance.
    """
    hotspots = tuple(report.hotspots)  # the report ranks them (worst first): keep its order
    if report.hotspots_total <= len(report.hotspots):
        pairs = np.array([h.pair for h in hotspots], dtype=np.int64).reshape(-1, 2)
    else:
        close = closest_approach(recording, params.warning_distance_m)
        near = close.d_min_m < params.warning_distance_m
        pairs = np.stack([close.i[near], close.j[near]], axis=1).astype(np.int64)
    sep = np.array([np.inf if d is None else d for d in report.timeline.min_separation_m],
                   dtype=np.float64)
    return ShowFigures(
        hotspots=hotspots,
        timeline_t_s=np.asarray(report.timeline.t_s, dtype=np.float64),
        timeline_min_separation_m=sep,
        max_p_coll=float(report.max_p_coll),
        makespan_m=float(report.makespan_m),
        candidate_pairs=pairs,
        obstacle_hotspots=tuple(report.obstacle_hotspots),
    )


def score(recording: Recording, params: ScoringParams) -> ShowFigures:
    """Score ``recording`` with :func:`planner.report.build_report` and digest it."""
    return figures_from_report(recording, build_report(recording, params), params)
