"""The short text ``showlab run``, ``showlab score`` and ``showlab plan`` print for a report.

Numbers read as a person would write them: counts agree with their nouns ("1 drone",
"2 drones"), distances in centimetres below 10 m and decimetres above, probabilities to three
significant figures, a Gaussian P_coll below what a double holds as "< 1e-300".
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

from planner.findings import id_list, ids_text
from planner.metrics import SEVERITY_LABELS

if TYPE_CHECKING:
    from planner.report import Report

def plural(count: int, noun: str, nouns: str | None = None) -> str:
    """``"1 drone"``, ``"2 drones"`` (``nouns``: an irregular plural)."""
    return f"{count} {noun if count == 1 else nouns or noun + 's'}"


def metres(x: float) -> str:
    """A distance: ``"0.80 m"``, ``"15.0 m"``, ``"1234.5 m"``."""
    return f"{x:.2f} m" if abs(x) < 10 else f"{x:.1f} m"


def probability(p: float) -> str:
    """Three significant figures (``"0.000188"``, ``"1e-22"``), exact 0 and 1 as such."""
    return "0" if p == 0 else f"{p:.3g}"


def probability_from_log10(log10_p: float | None) -> str:
    """A probability given by its log10; below the float64 range (1e-300) it reads
    ``"< 1e-300"``; None or -inf (no pair) read 0."""
    if log10_p is None or log10_p == -math.inf:
        return "0"
    return "< 1e-300" if log10_p < -300 else probability(10.0 ** log10_p)


def _script_line(report: Report) -> str | None:
    s = report.script
    if s is None:
        return None
    name = s.name or "the script"
    if s.outcome == "ok":
        return f"script: {name} ran to its end"
    what = {"error": "stopped with an error", "timeout": "was stopped for running too long",
            "time_limit": "was stopped at the show's time limit"}[s.outcome]
    return f"script: {name} {what}" + (f": {s.message}" if s.message else "")


def _hotspot_line(report: Report) -> str:
    if report.hotspots_total == 0:
        return "hotspots: none"
    counts: dict[str, int] = {}
    for h in report.hotspots:  # most severe first, so the classes come out in that order
        counts[h.severity] = counts.get(h.severity, 0) + 1
    parts = ", ".join(f"{n} {SEVERITY_LABELS[k]}" for k, n in counts.items())
    return f"hotspots: {report.hotspots_total} ({parts})"


def _obstacle_line(report: Report) -> str | None:
    """Obstacles: how many, the closest clearance (whose, when), contacts and hotspots."""
    r = report
    if not r.obstacles:
        return None
    head = f"obstacles: {r.obstacles}"
    if r.min_obstacle_clearance_m is None:
        return head + ", no drone flew"
    spot = next((h for h in r.obstacle_hotspots
                 if (h.drone, h.obstacle) == (r.min_obstacle_clearance_drone,
                                              r.min_obstacle_clearance_obstacle)), None)
    whose = spot.name if spot else f"obstacle {r.min_obstacle_clearance_obstacle}"
    return (head + f", min clearance {metres(r.min_obstacle_clearance_m)} (drone "
            f"{r.min_obstacle_clearance_drone}, {whose}, at t = "
            f"{r.min_obstacle_clearance_t_s:.2f} s), "
            f"{plural(r.obstacle_collisions, 'contact')}, "
            f"{plural(r.obstacle_hotspots_total, 'hotspot')}")


def summary_lines(report: Report) -> list[str]:
    """Drones, duration, the script's outcome, collisions, closest approach, P_coll pass/fail,
    hotspots, obstacles (if any), the longest flight, completion, the link, then every
    warning."""
    r = report
    lines = [f"drones: {r.drones}, duration {r.duration_s:.1f} s, "
             f"mission time {r.mission_time_s:.1f} s"]
    script = _script_line(r)
    if script:
        lines.append(script)
    lines.append(f"collisions: {r.collisions}"
                 + (f" ({plural(len(r.crashed), 'drone')} crashed: {id_list(r.crashed)})"
                    if r.crashed else ""))
    if r.min_separation_m is not None:
        i, j = r.min_separation_pair
        lines.append(f"closest approach: {metres(r.min_separation_m)} "
                     f"(drones {i} and {j} at t = {r.min_separation_t_s:.2f} s)")
    else:
        lines.append("closest approach: none (no two drones flew together)")
    verdict = "PASS" if r.p_coll_ok else "FAIL"
    lines.append(f"max P_coll: {probability(r.max_p_coll)} (epsilon {r.params.epsilon:g}) "
                 f"{verdict}; Gaussian model: "
                 f"{probability_from_log10(r.log10_max_p_coll_gaussian)}")
    lines.append(_hotspot_line(r))
    obstacles = _obstacle_line(r)
    if obstacles:
        lines.append(obstacles)
    lines.append(f"longest flight {metres(r.makespan_m)}, total distance "
                 f"{metres(r.total_distance_m)}")
    if r.completed is not None:
        lines.append("completion: all drones on target" if r.completed else
                     f"completion: {plural(len(r.not_completed), 'drone')} off target "
                     f"({ids_text(r.not_completed)})")
    if r.link is not None:
        lost, failed = round(r.link.get("lost", 0)), round(r.link.get("failed", 0))
        lines.append(f"link: {plural(lost, 'packet')} lost, {plural(failed, 'command')} failed")
    if r.warnings:
        lines.append(f"{plural(len(r.warnings), 'warning')}:")
        lines += [f"  {w.code}: {w.message}" for w in r.warnings]
    else:
        lines.append("warnings: none")
    return lines
