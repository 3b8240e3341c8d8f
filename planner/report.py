"""``report.json``: the score of one show, as one pydantic model (:class:`Report`).

``build_report(recording, params)`` runs the exact closest-approach scan, both P_coll models
and the flight metrics; ``Report.write(path)`` writes it atomically; ``summary_lines()`` is
the short text ``showlab run`` and ``showlab score`` print.  The JSON schema
(``Report.model_json_schema()``) is documented in ``docs/report-schema.md``.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from planner.atomic import write_atomic
from planner.clearance import Clearance, obstacle_clearance
from planner.collision import closest_approach
from planner.envelope import ACCEL_WINDOW_S, EXACT, FLOWN
from planner.findings import WARNING_CODES, Outcome, findings, script_outcome
from planner.limits import DroneLimits, ScoringParams
from planner.metrics import (
    SEVERITY_LABELS,
    Severity,
    completion,
    flight_metrics,
    hotspots,
    timeline,
)
from planner.recording import EventKind, Recording
from planner.risk import (
    SEED_CAP_NOTE,
    log10_p_coll_gaussian,
    max_p_coll,
    required_separation_m,
)
from planner.summary import summary_lines

REPORT_SCHEMA_VERSION = 2
#: Hotspots listed in the report at most (the count of all of them is ``hotspots_total``).
MAX_HOTSPOTS = 1000
DEFAULT_PARAMS = ScoringParams()
DEFAULT_LIMITS = DroneLimits()


class ParamsUsed(ScoringParams):
    """The scoring parameters this report was computed with, and how the seed model reads."""

    seed_model_note: str = Field(SEED_CAP_NOTE, description="the seed model is capped at eta")
    required_separation_m: float = Field(
        description="distance a pair must keep for the seed P_coll to stay below epsilon, m")


class HotspotModel(BaseModel):
    """A pair that came closer than the warning distance, and how severe that was."""

    model_config = ConfigDict(frozen=True)

    pair: tuple[int, int] = Field(description="drone ids (i < j)")
    severity: Severity = Field(
        description="collision: d <= 2 drone_radius (contact); below_d_safe: d <= d_safe; "
                    "below_warning: d < warning_distance")
    t_s: float = Field(description="time of the closest approach, s")
    place_m: tuple[float, float, float] = Field(
        description="midpoint of the pair at that time, m (x east, y north, z up)")
    distance_m: float = Field(description="continuous minimum distance, m")
    p_coll: float = Field(description="seed-model P_coll (capped at eta)")
    p_coll_gaussian: float = Field(description="Gaussian position-error P_coll (0 below 1e-308)")
    log10_p_coll_gaussian: float = Field(description="log10 of p_coll_gaussian, finite in the "
                                         "deep tail")

    def describe(self) -> str:
        """One line for people: its class, which drones, how close, when."""
        i, j = self.pair
        return (f"{SEVERITY_LABELS[self.severity]}: drones {i} and {j}, "
                f"{self.distance_m:.2f} m apart at t = {self.t_s:.2f} s")


class ObstacleHotspotModel(BaseModel):
    """A drone that came within the warning distance of an obstacle, at its closest."""

    model_config = ConfigDict(frozen=True)

    drone: int = Field(description="drone id")
    obstacle: int = Field(description="index into the recording's meta obstacles")
    name: str = Field(description='how people read it: "obstacle 2 (tower)"')
    t_s: float = Field(description="time of the smallest clearance, s")
    place_m: tuple[float, float, float] = Field(description="the drone's position then, m")
    clearance_m: float = Field(
        description="surface distance minus drone_radius, m (<= 0: they touched)")

    def describe(self) -> str:
        """One line for people: which drone, which obstacle, how close, when."""
        return (f"drone {self.drone} and {self.name}: clearance {self.clearance_m:.2f} m at "
                f"t = {self.t_s:.2f} s")


class TimelineModel(BaseModel):
    """Binned series (at most ~500 points), one value per bin starting at ``t_s``."""

    t_s: list[float] = Field(description="bin start times, s")
    min_separation_m: list[float | None] = Field(
        description="nearest-pair distance at the bin's first sample, m, lowered to the exact "
                    "closest approach of any pair whose closest approach (below the warning "
                    "distance) falls in the bin; null when fewer than two drones are alive")
    speed_p50_mps: list[float] = Field(description="median speed of alive drones, m/s")
    speed_p90_mps: list[float] = Field(description="90th-percentile speed, m/s")
    speed_max_mps: list[float] = Field(description="largest speed within the bin, m/s")


class ScriptModel(BaseModel):
    """How the script that flew the show ended."""

    model_config = ConfigDict(frozen=True)

    name: str | None = Field(description="the script's file name")
    outcome: Outcome = Field(
        description="ok; error (an exception); timeout (stopped for running too long); "
                    "time_limit (the show reached its time limit)")
    message: str | None = Field(description="what went wrong (null when ok)")


class WarningModel(BaseModel):
    """Something about the show a person (or a grader) must know."""

    model_config = ConfigDict(frozen=True)

    code: str = Field(description="one of: " + "; ".join(
        f"{code}: {meaning}" for code, meaning in WARNING_CODES.items()))
    message: str = Field(description="one sentence for people")
    drones: list[int] = Field(description="the drones concerned (empty: the whole show)")


class Report(BaseModel):
    """The score of one show.  Distances in metres, times in seconds, energy in watt-hours."""

    schema_version: int = Field(REPORT_SCHEMA_VERSION, description="report format version")
    drones: int = Field(description="number of drones")
    samples: int = Field(description="number of recorded samples")
    duration_s: float = Field(description="recording length, s")
    makespan_m: float = Field(description="J: the longest path flown by any drone, m")
    mission_time_s: float = Field(description="first movement of any drone to the last, s")
    total_distance_m: float = Field(description="sum of all drones' path lengths, m")
    mean_distance_m: float = Field(description="mean path length per drone, m")
    max_speed_mps: float = Field(description="largest 3-D speed of a flying drone, m/s")
    max_horizontal_speed_mps: float = Field(description="largest horizontal speed, m/s")
    max_climb_mps: float = Field(description="largest upward speed, m/s")
    max_descent_mps: float = Field(description="largest downward speed, m/s")
    max_accel_mps2: float = Field(
        description=f"largest sustained acceleration: the mean over {ACCEL_WINDOW_S:g} s of "
                    f"recorded velocity, airborne throughout, m/s^2")
    peak_accel_mps2: float = Field(
        description="largest acceleration over one sample interval of recorded velocity, "
                    "airborne at both ends, m/s^2")
    speed_within_limits: bool = Field(
        description=f"horizontal/climb/descent speeds within DroneLimits (x "
                    f"{FLOWN.speed:g}: tracking allowance; x {EXACT.speed:g} for a kinematic "
                    f"recording)")
    accel_within_limits: bool = Field(
        description=f"max_accel_mps2 within {FLOWN.sustained_accel:g}x and "
                    f"peak_accel_mps2 within {FLOWN.peak_accel:g}x DroneLimits' "
                    f"max_accel_mps2 ({EXACT.peak_accel:g}x both for a kinematic recording; "
                    f"see planner/envelope.py)")
    smoothness_jerk_m2ps5: float = Field(
        description="mean over drones of the squared-jerk integral, m^2/s^5 (lower: smoother)")
    energy_wh_total: float = Field(description="energy estimate of all drones, Wh")
    energy_wh_max: float = Field(description="energy estimate of the hungriest drone, Wh")
    min_separation_m: float | None = Field(
        description="exact continuous minimum distance over all pairs and all time "
                    "(null with fewer than two drones)")
    min_separation_pair: tuple[int, int] | None = Field(description="the pair (i < j)")
    min_separation_t_s: float | None = Field(description="when it happened, s")
    max_p_coll: float = Field(description="largest seed-model P_coll over all pairs")
    max_p_coll_pair: tuple[int, int] | None = Field(
        description="the pair that sets max_p_coll (the closest pair: both models decrease "
                    "with distance)")
    max_p_coll_gaussian: float = Field(description="largest Gaussian-model P_coll")
    log10_max_p_coll_gaussian: float | None = Field(
        description="log10 of max_p_coll_gaussian (finite where the value underflows)")
    p_coll_ok: bool = Field(description="max_p_coll < epsilon")
    collisions: int = Field(description="collision events in the recording")
    crashed: list[int] = Field(description="drones whose last state is CRASHED")
    completed: bool | None = Field(
        description="every drone ended within the completion tolerance of its target "
                    "(null when the show has no targets)")
    not_completed: list[int] = Field(description="drones that did not reach their target")
    hotspots: list[HotspotModel] = Field(
        description=f"pairs closer than the warning distance (pairs of parked drones, both "
                    f"LANDED, left out), most severe first: collisions, then below d_safe, "
                    f"then below the warning distance, closest first in each "
                    f"(at most {MAX_HOTSPOTS})")
    hotspots_total: int = Field(description="number of pairs closer than the warning distance")
    pairs_examined: int = Field(description="narrow-phase pair-intervals solved exactly")
    obstacles: int = Field(0, description="obstacles in the recording's meta")
    obstacle_collisions: int = Field(0, description="obstacle_collision events (a drone "
                                     "touched an obstacle and crashed)")
    min_obstacle_clearance_m: float | None = Field(
        None, description="smallest drone-obstacle clearance over the show, continuous: "
                          "surface distance minus drone_radius, m (null without obstacles "
                          "or flying drones; <= 0: contact)")
    min_obstacle_clearance_drone: int | None = Field(None, description="the drone")
    min_obstacle_clearance_obstacle: int | None = Field(None, description="the obstacle")
    min_obstacle_clearance_t_s: float | None = Field(None, description="when, s")
    obstacle_hotspots: list[ObstacleHotspotModel] = Field(
        default_factory=list,
        description=f"(drone, obstacle) pairs whose clearance fell below the warning "
                    f"distance, closest first (at most {MAX_HOTSPOTS}; landed and crashed "
                    f"drones left out)")
    obstacle_hotspots_total: int = Field(
        0, description="number of pairs whose clearance fell below the warning distance")
    timeline: TimelineModel = Field(description="series for plots")
    params: ParamsUsed = Field(description="the scoring parameters used")
    limits: DroneLimits = Field(description="the flight envelope speeds were checked against")
    link: dict[str, float] | None = Field(
        description="link totals over drones (latency_mean_s: mean), null without a radio link")
    script: ScriptModel | None = Field(
        description="how the script ended; null when the recording did not come from a "
                    "script (a sampled plan)")
    warnings: list[WarningModel] = Field(
        description="what went wrong, most serious first (empty: nothing)")

    def write(self, path: str | Path) -> Path:
        """Write the report as JSON atomically (a ``.partial`` file beside it, then rename)."""
        text = self.model_dump_json(indent=2)
        return write_atomic(path, lambda tmp: tmp.write_text(text, encoding="utf-8"))

    def summary_lines(self) -> list[str]:
        """A short human summary (see :mod:`planner.summary`)."""
        return summary_lines(self)


def _finite(x: float) -> float | None:
    return float(x) if math.isfinite(x) else None


def _obstacle_fields(recording: Recording, clear: Clearance | None) -> dict:
    """The report's obstacle fields from the clearance scan (none: the defaults)."""
    if clear is None:
        return {}
    near = clear.closest
    return {
        "obstacles": len(recording.meta.get("obstacles") or ()),
        "obstacle_collisions": len(recording.events_of(EventKind.OBSTACLE_COLLISION)),
        "min_obstacle_clearance_m": None if near is None else near.clearance_m,
        "min_obstacle_clearance_drone": None if near is None else near.drone,
        "min_obstacle_clearance_obstacle": None if near is None else near.obstacle,
        "min_obstacle_clearance_t_s": None if near is None else near.t_s,
        "obstacle_hotspots": [ObstacleHotspotModel(
            drone=h.drone, obstacle=h.obstacle, name=h.name, t_s=h.t_s, place_m=h.place_m,
            clearance_m=h.clearance_m) for h in clear.hotspots],
        "obstacle_hotspots_total": clear.hotspots_total,
    }


def link_totals(recording: Recording) -> dict[str, float] | None:
    """Sum of each per-drone link statistic (mean for ``latency_mean_s``); None without link."""
    if not recording.link:
        return None
    return {name: float(np.mean(v) if name == "latency_mean_s" else np.sum(v))
            for name, v in recording.link.items()}


def build_report(recording: Recording, params: ScoringParams = DEFAULT_PARAMS,
                 targets: np.ndarray | None = None,
                 limits: DroneLimits = DEFAULT_LIMITS) -> Report:
    """Score a recording.  ``targets`` (N, 3) overrides ``recording.targets`` for completion."""
    within = max(params.warning_distance_m, params.d_safe_m)
    approaches = closest_approach(recording, within)
    m = flight_metrics(recording, limits)
    env = m.envelope
    done = completion(recording, params.completion_tolerance_m, targets)
    spots = hotspots(approaches, params, MAX_HOTSPOTS,
                     [e.drones[:2] for e in recording.events_of(EventKind.COLLISION)])
    risk = max_p_coll(np.array([approaches.min_separation_m]),
                      np.array([approaches.min_pair[0]]), np.array([approaches.min_pair[1]]),
                      params)
    log_g = float(log10_p_coll_gaussian(risk.d_min_m, params)) if math.isfinite(
        risk.d_min_m) else None
    tl = timeline(recording, approaches, m)
    clear = obstacle_clearance(recording, params.drone_radius_m, params.warning_distance_m,
                               MAX_HOTSPOTS)
    script = script_outcome(recording.meta)
    has_pair = math.isfinite(approaches.min_separation_m)
    return Report(
        drones=recording.n_drones, samples=recording.n_samples, duration_s=recording.duration_s,
        makespan_m=m.makespan_m, mission_time_s=m.mission_time_s,
        total_distance_m=m.total_distance_m, mean_distance_m=m.mean_distance_m,
        max_speed_mps=m.max_speed_mps, max_horizontal_speed_mps=env.horizontal.peak,
        max_climb_mps=env.climb.peak, max_descent_mps=env.descent.peak,
        max_accel_mps2=env.sustained_accel.peak, peak_accel_mps2=env.peak_accel.peak,
        speed_within_limits=env.speed_ok,
        accel_within_limits=env.accel_ok, smoothness_jerk_m2ps5=m.mean_squared_jerk_integral,
        energy_wh_total=float(m.energy_wh.sum()), energy_wh_max=float(m.energy_wh.max(initial=0)),
        min_separation_m=_finite(approaches.min_separation_m),
        min_separation_pair=approaches.min_pair if has_pair else None,
        min_separation_t_s=approaches.min_time_s if has_pair else None,
        max_p_coll=risk.p_coll, max_p_coll_pair=risk.pair if has_pair else None,
        max_p_coll_gaussian=risk.p_coll_gaussian, log10_max_p_coll_gaussian=log_g,
        p_coll_ok=risk.ok,
        collisions=len(recording.events_of(EventKind.COLLISION)),
        crashed=recording.crashed_ids(),
        completed=done.completed, not_completed=done.not_completed,
        hotspots=[HotspotModel(pair=(h.i, h.j), t_s=h.t_s, place_m=h.place_m,
                               distance_m=h.distance_m, p_coll=h.p_coll,
                               p_coll_gaussian=10.0 ** h.log10_p_coll_gaussian,
                               log10_p_coll_gaussian=h.log10_p_coll_gaussian,
                               severity=h.severity) for h in spots],
        hotspots_total=int(np.count_nonzero(approaches.d_min_m < params.warning_distance_m)),
        pairs_examined=approaches.pairs_examined,
        **_obstacle_fields(recording, clear),
        timeline=TimelineModel(t_s=tl.t_s.tolist(),
                               min_separation_m=[_finite(d) for d in tl.min_separation_m],
                               speed_p50_mps=tl.speed_p50_mps.tolist(),
                               speed_p90_mps=tl.speed_p90_mps.tolist(),
                               speed_max_mps=tl.speed_max_mps.tolist()),
        params=ParamsUsed(**params.model_dump(), required_separation_m=required_separation_m(
            params)),
        limits=limits,
        link=link_totals(recording),
        script=None if script is None else ScriptModel(
            name=script.name, outcome=script.outcome, message=script.message),
        warnings=[WarningModel(code=f.code, message=f.message, drones=f.drones)
                  for f in findings(recording, env, script)],
    )


def _type_name(schema: dict, defs: dict) -> str:
    """A short readable type for a JSON-schema property."""
    if "$ref" in schema:
        name = schema["$ref"].rsplit("/", 1)[-1]
        values = defs.get(name, {}).get("enum")
        return name if values is None else " / ".join(f'"{v}"' for v in values)
    if "anyOf" in schema:
        return " or ".join(_type_name(s, defs) for s in schema["anyOf"])
    kind = schema.get("type", "any")
    if kind == "array":
        if "prefixItems" in schema:
            return "[" + ", ".join(_type_name(s, defs) for s in schema["prefixItems"]) + "]"
        return f"list of {_type_name(schema.get('items', {}), defs)}"
    if kind == "object" and "additionalProperties" in schema:
        return f"object of {_type_name(schema['additionalProperties'], defs)}"
    return str(kind)


#: Descriptions of the shared ScoringParams and DroneLimits fields (defined without them).
_SHARED_FIELD_DESCRIPTIONS = {
    "drone_radius_m": "collision radius of one drone, m (P_gauss uses contact at 2r)",
    "d_safe_m": "seed model: distance at or below which P_coll = eta, m",
    "warning_distance_m": "pairs closer than this are hotspots, m",
    "sigma_m": "seed model: width of the Gaussian fall-off beyond d_safe, m",
    "eta": "seed model: P_coll at or below d_safe (the cap)",
    "epsilon": "requirement: max P_coll < epsilon",
    "sigma_pos_m": "Gaussian model: position error std per axis per drone, m",
    "completion_tolerance_m": "a drone within this of its target at the end completed, m",
    "max_speed_horizontal_mps": "m/s",
    "max_speed_up_mps": "m/s",
    "max_speed_down_mps": "m/s",
    "max_accel_mps2": "m/s^2",
}


def _field_table(schema: dict, defs: dict) -> list[str]:
    rows = ["| field | type | description |", "|---|---|---|"]
    for name, prop in schema["properties"].items():
        text = prop.get("description") or _SHARED_FIELD_DESCRIPTIONS.get(name, "")
        rows.append(f"| `{name}` | {_type_name(prop, defs)} | {text.replace('|', '/')} |")
    return rows


def schema_markdown() -> str:
    """``docs/report-schema.md``: field tables of :class:`Report` and its parts, then the full
    JSON schema.  Regenerate with ``python -m planner.report > docs/report-schema.md``."""
    import json

    schema = Report.model_json_schema()
    defs = schema.get("$defs", {})
    lines = ["# report.json", "",
             "Written by `showlab run` and `showlab score` through `planner.report` "
             "(`build_report(recording, params)`, `Report.write(path)`). Units: metres, "
             "seconds, m/s, m/s^2, watt-hours. Generated from the pydantic model: "
             "`python -m planner.report > docs/report-schema.md` (a test keeps it in sync).",
             "", f"## Report (schema_version {REPORT_SCHEMA_VERSION})", "",
             schema.get("description", ""), "", *_field_table(schema, defs)]
    for name, sub in defs.items():
        if "properties" not in sub:  # an enum: its values are written where it is used
            continue
        lines += ["", f"## {name}", "", sub.get("description", "").strip(), "",
                  *_field_table(sub, defs)]
    lines += ["", "## JSON schema", "", "```json", json.dumps(schema, indent=2), "```", ""]
    return "\n".join(lines)


if __name__ == "__main__":
    print(schema_markdown(), end="")
