"""The run page's content from a finished run: headline figures, hotspots, charts, output.

Everything comes from the run's stored report and files; the recording is read only for the
path length per drone (the report has the longest, not each).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from markupsafe import Markup

from planner.recording import Recording
from server.pages.plots import Mark, Series, bar_chart, line_chart

#: The script's output shown on the page at most (characters): the first and the last part.
OUTPUT_HEAD, OUTPUT_TAIL = 6000, 6000


@dataclass(frozen=True)
class Figure:
    label: str
    value: str
    ok: bool | None  # None: no verdict, just a number


def headline(report: dict[str, Any], target: dict[str, Any] | None = None) -> list[Figure]:
    """Max P_coll against epsilon, min separation against d_safe, makespan, mission time,
    completion: of the assignment's ``target`` formation when the run was graded against one
    (its stored ``TargetResult``), else of the recording's own per-drone targets."""
    p = report["params"]
    eps, d_safe = p["epsilon"], p["d_safe_m"]
    sep = report.get("min_separation_m")
    return [
        Figure("Max P(collision)", f"{report['max_p_coll']:.1e} (ε {eps:.0e})",
               report["max_p_coll"] < eps),
        Figure("Min separation", "—" if sep is None else f"{sep:.2f} m (d_safe {d_safe:g} m)",
               None if sep is None else sep >= d_safe),
        Figure("Makespan", f"{report['makespan_m']:.1f} m", None),
        Figure("Mission time", f"{report['mission_time_s']:.1f} s", None),
        completion(report) if target is None else formation_completion(target),
        Figure("Collisions", str(report["collisions"]), report["collisions"] == 0),
    ]


def completion(report: dict[str, Any]) -> Figure:
    """Every drone within the completion tolerance of its own target at the end."""
    completed = report.get("completed")
    return Figure("Completion", "no targets" if completed is None else
                  ("every drone on target" if completed else
                   f"{len(report['not_completed'])} drone(s) off target"), completed)


def formation_completion(target: dict[str, Any]) -> Figure:
    """The target formation: when every point was first occupied and how long it held, or
    how much of it the show reached (a ``TargetResult``'s fields; times s, gaps m)."""
    if target["reached"]:
        return Figure("Completion", f"target formation reached at {target['first_s']:.1f} s, "
                                    f"held {target['hold_s']:.1f} s", True)
    gap = target["worst_gap_m"]
    return Figure("Completion", f"target formation not reached: {100 * target['visited']:.0f} % "
                  "of its points visited" + ("" if gap is None else
                                             f", worst gap {gap:.2f} m"), False)


def charts(report: dict[str, Any], path_lengths: np.ndarray | None) -> list[Markup]:
    tl, p = report["timeline"], report["params"]
    seps = [s for s in tl["min_separation_m"] if s is not None]
    out = [line_chart(
        "Minimum separation over time",
        f"Nearest pair distance; lowest {min(seps):.2f} m; d_safe {p['d_safe_m']:g} m, warning "
        f"{p['warning_distance_m']:g} m." if seps else "No pair of drones alive.",
        tl["t_s"], [Series("min separation", tl["min_separation_m"])], "time (s)",
        "distance (m)", [Mark(p["d_safe_m"], f"d_safe {p['d_safe_m']:g} m", "danger"),
                         Mark(p["warning_distance_m"],
                              f"warning {p['warning_distance_m']:g} m", "warn")]),
        line_chart(
        "Speed over time",
        f"Median, 90th percentile and largest speed of flying drones; top "
        f"{report['max_speed_mps']:.2f} m/s.",
        tl["t_s"], [Series("median", tl["speed_p50_mps"]), Series("p90", tl["speed_p90_mps"]),
                    Series("max", tl["speed_max_mps"])], "time (s)", "speed (m/s)")]
    if path_lengths is not None:
        out.append(bar_chart(
            "Path length per drone",
            f"Distance flown by each of {path_lengths.size} drones; longest "
            f"{path_lengths.max():.1f} m (the makespan).", path_lengths, "drone", "path (m)"))
    return out


def path_lengths(recording_file: Path) -> np.ndarray | None:
    """Distance flown by each drone (N,), metres; None when the recording is missing."""
    if not recording_file.exists():
        return None
    pos = Recording.load(recording_file).pos
    if pos.shape[0] < 2:
        return np.zeros(pos.shape[1])
    return np.linalg.norm(np.diff(pos.astype(np.float64), axis=0), axis=2).sum(axis=0)


def clipped_output(text: str) -> tuple[str, int]:
    """The output as shown (head and tail kept) and how many characters were left out."""
    if len(text) <= OUTPUT_HEAD + OUTPUT_TAIL:
        return text, 0
    cut = len(text) - OUTPUT_HEAD - OUTPUT_TAIL
    return (f"{text[:OUTPUT_HEAD]}\n… {cut} characters left out (download the whole output) "
            f"…\n{text[-OUTPUT_TAIL:]}", cut)
