"""The assignment format (``assignments/<slug>/assignment.yaml``) as pydantic models.

Pure data and validation: no database, no simulator run. :class:`Assignment` maps its
constraints onto :class:`planner.limits.ScoringParams`, :class:`~planner.limits.DroneLimits`,
:class:`~planner.limits.Geofence` and, per scenario, :class:`server.sim.config.EngineConfig`.
Every field is described in docs/assignments.md. Units are SI and named.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator, model_validator
from scipy.spatial import cKDTree

from planner import formations
from planner.formation_files import load_formation
from planner.limits import DroneLimits, Geofence, ScoringParams
from planner.obstacles import Obstacle, ObstacleSet, label
from server.grading.criteria import (
    Check,
    Operand,
    Scale,
    check_partial_side,
    parse_check,
    parse_operand,
)
from server.runner.leader import LeaderPath
from server.sim.config import DisturbanceConfig, EngineConfig, Fidelity, LinkConfig
from server.sim.obstacle_field import ObstacleField

#: How finely the leader's path is checked against the obstacles at load, s of its reference.
LEADER_CHECK_STEP_S = 0.1

#: Formation generators an assignment may name (``planner.formations``), by ``shape``.
GENERATORS = {name: getattr(formations, name) for name in (
    "grid", "grid3d", "line", "ring", "polygon", "star", "heart", "sphere", "helix")}


class _Model(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid")


class FormationSpec(_Model):
    """A formation by generator (``shape`` + ``spacing_m`` + ``params``, the generator's
    keyword arguments) or by ``file`` (JSON from ``showlab formation``, or CSV of x,y,z with
    ``spacing_m``) beside the YAML. ``count``: its number of points (default: one per drone;
    more points than drones make a shape the drones trace rather than hold)."""

    shape: Literal[tuple(GENERATORS)] | None = None  # type: ignore[valid-type]
    file: str | None = None
    spacing_m: float | None = Field(None, gt=0)
    count: int | None = Field(None, ge=1, le=100_000)
    params: dict[str, Any] = Field(default_factory=dict)

    @model_validator(mode="after")
    def _one_source(self) -> FormationSpec:
        if (self.shape is None) == (self.file is None):
            raise ValueError("give exactly one of 'shape' (a generator) or 'file'")
        if self.shape is not None and self.spacing_m is None:
            raise ValueError("a generated formation needs 'spacing_m'")
        if self.file is not None and self.params:
            raise ValueError("'params' only go with 'shape'")
        return self

    def points(self, drones: int, base_dir: Path) -> np.ndarray:
        """(count or drones, 3) float64 metres. ValueError saying what is wrong (spacing,
        count, file)."""
        n = self.count or drones
        if self.shape is not None:
            return GENERATORS[self.shape](n, self.spacing_m, **self.params).points
        path = base_dir / self.file
        if path.suffix.lower() == ".csv":
            if self.spacing_m is None:
                raise ValueError("a CSV formation needs 'spacing_m'")
            pts = formations.from_csv(path, self.spacing_m).points
        else:
            pts = load_formation(path).points
        if len(pts) != n:
            raise ValueError(f"{self.file} has {len(pts)} points, {n} are wanted")
        return pts


class Constraints(ScoringParams, DroneLimits):
    """Scoring parameters (every :class:`ScoringParams` field), the flight envelope (every
    :class:`DroneLimits` field), the geofence and the show's settings. The names are those of
    the planner's models, so a criterion names them as they are (``epsilon``, ``d_safe_m``)."""

    geofence: Geofence = Geofence()
    fidelity: Fidelity = "kinematic"
    time_limit_s: float = Field(120.0, gt=0, description="simulated show time, s")
    wall_limit_s: float = Field(60.0, gt=0, description="wall clock per scenario run, s")

    def numbers(self) -> dict[str, float]:
        """The numeric constraints by name (what a criterion's threshold may refer to)."""
        return {k: float(v) for k, v in self.model_dump().items()
                if isinstance(v, int | float) and not isinstance(v, bool)}


class Scenario(_Model):
    """One seeded run: ``validation`` (students see it) or ``test`` (hidden; it counts)."""

    name: str = Field(pattern=r"^[A-Za-z0-9_-]+$")
    kind: Literal["validation", "test"]
    seed: int = Field(0, ge=0)
    link: LinkConfig = LinkConfig()
    disturbances: DisturbanceConfig = DisturbanceConfig()
    obstacle_field: ObstacleField | None = Field(
        None, description="a seeded random field of static obstacles (server.sim.obstacle_field)"
        " beside the assignment's own obstacles: hidden fields make test scenarios")


class Criterion(_Model):
    """A weighted check over the graded namespace (see :mod:`server.grading.criteria`)."""

    name: str = Field(pattern=r"^[A-Za-z0-9_-]+$")
    weight: float = Field(gt=0)
    check: str
    partial: str | None = None
    scale: Scale = "linear"
    description: str | None = None

    @field_validator("check")
    @classmethod
    def _check_parses(cls, v: str) -> str:
        parse_check(v)
        return v

    @field_validator("partial")
    @classmethod
    def _partial_parses(cls, v: str | None) -> str | None:
        if v is not None:
            parse_operand(v)
        return v

    @model_validator(mode="after")
    def _partial_needs_an_order(self) -> Criterion:
        if self.partial is not None and self.parsed.op not in ("<", "<=", ">", ">="):
            raise ValueError("'partial' needs a <, <=, > or >= check")
        return self

    @property
    def parsed(self) -> Check:
        return parse_check(self.check)

    @property
    def partial_operand(self) -> Operand | None:
        return None if self.partial is None else parse_operand(self.partial)


class Assignment(_Model):
    """One assignment file. ``start`` None: the drones start on their home grid (landed)."""

    title: str
    summary: str
    drones: int = Field(ge=1, le=10_000)
    start: FormationSpec | None = None
    target: FormationSpec
    constraints: Constraints = Constraints()
    reference: dict[str, float] = Field(
        default_factory=dict, description="reference values a threshold may name "
        "(reference.makespan_m): from grading solution.py, written here")
    scenarios: list[Scenario] = Field(min_length=1)
    rubric: list[Criterion] = Field(min_length=1)
    obstacles: tuple[Obstacle, ...] = Field(
        (), description="obstacles every scenario's show has (planner.obstacles: cylinders and "
        "spheres, static or on a path); a rubric may check min_obstacle_clearance_m")
    leader: LeaderPath | None = Field(
        None, description="a drone the grader flies along a path itself (the script may not "
        "command it) and the followers' slots behind it (server.runner.leader); a rubric "
        "checks formation.* (server.grading.follow_check)")
    accepts: list[Literal["script", "show"]] = Field(
        default=["script"], min_length=1, description="what a student may submit: a script, "
        "and/or a show from the show builder (graded as its generated script)")

    @field_validator("scenarios")
    @classmethod
    def _unique_scenarios(cls, v: list[Scenario]) -> list[Scenario]:
        _require_unique([s.name for s in v], "scenario")
        return v

    @field_validator("rubric")
    @classmethod
    def _unique_criteria(cls, v: list[Criterion]) -> list[Criterion]:
        _require_unique([c.name for c in v], "criterion")
        return v

    # ------------------------------------------------------------------ mapping
    def names(self) -> dict[str, float]:
        """What a threshold may name: every numeric constraint and ``reference.<key>``."""
        return self.constraints.numbers() | {f"reference.{k}": v for k, v in
                                             self.reference.items()}

    def scoring_params(self) -> ScoringParams:
        return ScoringParams(**_pick(self.constraints, ScoringParams))

    def drone_limits(self) -> DroneLimits:
        return DroneLimits(**_pick(self.constraints, DroneLimits))

    def engine_config(self, scenario: Scenario) -> EngineConfig:
        """The simulator's settings for one scenario (ValueError if they do not fit)."""
        c = self.constraints
        return EngineConfig(
            n_drones=self.drones, seed=scenario.seed, fidelity=c.fidelity,
            time_limit_s=c.time_limit_s, limits=self.drone_limits(), geofence=c.geofence,
            link=scenario.link, disturbances=scenario.disturbances,
            collision_radius_m=c.drone_radius_m, obstacles=self.obstacles,
            obstacle_field=scenario.obstacle_field)

    def start_points(self, base_dir: Path) -> np.ndarray:
        """(N, 3) metres: ``start``, or the landed home grid of the engine."""
        if self.start is None:
            return self.engine_config(self.scenarios[0]).home_positions()
        return self.start.points(self.drones, base_dir)

    def target_points(self, base_dir: Path) -> np.ndarray:
        return self.target.points(self.drones, base_dir)

    @property
    def max_points(self) -> float:
        return float(sum(c.weight for c in self.rubric))

    def problems(self, base_dir: Path, known_field: Callable[[str], bool]
                 ) -> list[tuple[tuple, str]]:
        """What is wrong beyond the types, as ``(location, message)``: formations that cannot
        be built or sit closer than twice the completion tolerance, scenarios the simulator
        refuses, criteria naming unknown fields or values. ``known_field(path)`` says whether
        a check's field path exists in the graded namespace."""
        out: list[tuple[tuple, str]] = []
        for key in ("start", "target"):
            spec = getattr(self, key)
            if spec is None:
                continue
            try:
                pts = spec.points(self.drones, base_dir)
            except (ValueError, OSError) as exc:
                out.append(((key,), str(exc)))
                continue
            out += [((key,), m) for m in _tolerance_problems(pts, self.constraints)]
        out += self._leader_problems()
        for k, s in enumerate(self.scenarios):
            try:
                config = self.engine_config(s)
            except ValueError as exc:
                out.append((("scenarios", k), _first_line(exc)))
            else:
                where = ("scenarios", k, "obstacle_field") if s.obstacle_field else \
                    ("leader", "path_m")
                out += [(where, m) for m in self._leader_path_problems(config)]
            if self.constraints.fidelity == "kinematic" and s.disturbances != DisturbanceConfig():
                out.append((("scenarios", k, "disturbances"), "wind and position noise act on "
                            "the dynamic model only: set constraints.fidelity: dynamic"))
        names = self.names()
        for k, c in enumerate(self.rubric):
            check = c.parsed
            if not known_field(check.field):
                out.append((("rubric", k, "check"), f"unknown field {check.field!r}"))
            elif check.field.split(".")[0] == "formation" and self.leader is None:
                out.append((("rubric", k, "check"), f"{check.field!r} measures the followers "
                            "behind a scripted leader: this assignment has no 'leader'"))
            for what, operand in (("check", check.operand), ("partial", c.partial_operand)):
                if operand is not None and operand.name is not None and operand.name not in names:
                    out.append((("rubric", k, what), f"unknown name {operand.name!r}: a "
                                f"constraint or reference.<key> ({', '.join(sorted(names))})"))
            operands = (check.operand, c.partial_operand)
            if c.partial is not None and all(o.name is None or o.name in names for o in operands):
                try:
                    check_partial_side(check.op, float(check.operand.value(names)),
                                       float(c.partial_operand.value(names)))
                except (ValueError, TypeError) as exc:
                    out.append((("rubric", k, "partial"), str(exc)))
        return out


    def _leader_problems(self) -> list[tuple[tuple, str]]:
        """The leader's id, its number of slots and its speed against the show."""
        lead = self.leader
        if lead is None:
            return []
        out: list[tuple[tuple, str]] = []
        if lead.drone >= self.drones:
            out.append((("leader", "drone"), f"drone {lead.drone} is not in a show of "
                        f"{self.drones} drones (ids 0 to {self.drones - 1})"))
        if len(lead.slots_m) != self.drones - 1:
            out.append((("leader", "slots_m"), f"{len(lead.slots_m)} slots for "
                        f"{self.drones - 1} followers: give one per drone but the leader, in "
                        "id order"))
        if lead.speed_mps > self.constraints.max_speed_horizontal_mps:
            out.append((("leader", "speed_mps"), f"{lead.speed_mps:g} m/s is above the "
                        f"horizontal speed limit ({self.constraints.max_speed_horizontal_mps:g}"
                        " m/s): the leader could not keep to its schedule"))
        return out

    def _leader_path_problems(self, config: EngineConfig) -> list[str]:
        """The leader's reference must stay ``leader.clearance_m`` clear of every obstacle of
        the scenario (its field included), at the time it passes: else the grader's own drone
        would crash. Checked every :data:`LEADER_CHECK_STEP_S` of the reference."""
        lead = self.leader
        if lead is None or lead.drone >= self.drones or not config.world_obstacles:
            return []
        home = config.home_positions()[lead.drone]
        t = np.arange(0.0, lead.end_s(home) + LEADER_CHECK_STEP_S, LEADER_CHECK_STEP_S)
        pos, _ = lead.reference(home, t)
        world = ObstacleSet(config.world_obstacles)
        near = [world.nearest(pos[k:k + 1], float(t[k])) for k in range(len(t))] \
            if world.any_moving else [world.nearest(pos)]
        gap = np.concatenate([n.distance_m for n in near]) - config.collision_radius_m
        worst = int(np.argmin(gap))
        if gap[worst] >= lead.clearance_m:
            return []
        k = int(np.concatenate([n.obstacle for n in near])[worst])
        return [f"the leader's path passes {gap[worst]:.2f} m from "
                f"{label(config.world_obstacles[k], k)} at {t[worst]:.1f} s, closer than "
                f"leader.clearance_m ({lead.clearance_m:g} m): move the path, or give the "
                "obstacle field another seed, fewer obstacles or an area that spares it"]


def _pick(constraints: Constraints, model: type[BaseModel]) -> dict[str, Any]:
    return {k: getattr(constraints, k) for k in model.model_fields}


def _require_unique(names: list[str], what: str) -> None:
    seen = [n for k, n in enumerate(names) if n in names[:k]]
    if seen:
        raise ValueError(f"{what} names must be unique: {', '.join(sorted(set(seen)))} repeated")


def _tolerance_problems(points: np.ndarray, c: Constraints) -> list[str]:
    """Two formation points closer than 2 x tolerance could be held by one drone."""
    if len(points) < 2:
        return []
    closest = float(cKDTree(points).query(points, k=2)[0][:, 1].min())
    if closest <= 2 * c.completion_tolerance_m:
        return [f"two points are {closest:.2f} m apart, not more than twice the completion "
                f"tolerance ({c.completion_tolerance_m:g} m): one drone could hold both"]
    return []


def _first_line(exc: Exception) -> str:
    """The simulator's own sentence, without pydantic's framing."""
    if isinstance(exc, ValidationError):
        return "; ".join(e["msg"].removeprefix("Value error, ") for e in exc.errors())
    return str(exc)
