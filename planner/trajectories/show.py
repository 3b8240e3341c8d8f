"""Whole flights: from the home grid, through formations held in turn, back down to it.

A show file (JSON, :class:`ShowSpec`) lists steps; each step names a Formation JSON file (a path
relative to the show file), how long to hold it and optional LED keyframes. :func:`plan_show`
turns it into one :class:`~planner.trajectories.plan.Plan` (``showlab plan A.json B.json`` is
the two-step show "A, then B"):

1. every drone takes off vertically from its place on the simulator's home grid
   (:func:`planner.ground.ground_grid`, the same grid as ``EngineConfig.home_positions``) to
   the climb altitude (the grid spacing keeps the climbing drones apart);
2. each formation is reached by a transition planned with the step's method, then held;
   on arrival the drones take the formation's colours (per assigned point);
3. a last transition (``landing_method``, default ``auto``: all drones together when CAPT keeps
   the distance, else staged) brings the drones back over the grid, and they land vertically.

:func:`flight_plan` does steps 1 and 3 around any airborne plan.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationError

from planner.formation_files import load_formation
from planner.formations import Formation
from planner.ground import HOME_SPACING_M, ground_grid
from planner.leds import EFFECTS
from planner.limits import DroneLimits
from planner.trajectories.methods import check_method, plan_transition
from planner.trajectories.plan import WHITE, Plan, concatenate, from_moves

CLIMB_ALTITUDE_M = 5.0
#: Default method of every transition (see :mod:`planner.trajectories.methods`).
DEFAULT_METHOD = "auto"


def vertical_move(starts: np.ndarray, altitudes_m: np.ndarray | float, limits: DroneLimits,
                  method: str) -> Plan:
    """Every drone straight up or down from ``starts`` to ``altitudes_m``, together."""
    ends = np.array(starts, dtype=np.float64)
    ends[:, 2] = altitudes_m
    return from_moves(np.stack([starts, ends], axis=1), limits, method=method,
                      meta={"goal_of": list(range(len(ends)))})


def hold(positions: np.ndarray, duration_s: float, limits: DroneLimits) -> Plan:
    """Every drone hovers where it is for ``duration_s`` seconds."""
    return Plan(times=[0.0, duration_s], positions=np.stack([positions, positions], axis=1),
                method="hold", limits=limits, meta={"goal_of": list(range(len(positions)))})


def transition_note(to: str, move: Plan) -> dict[str, Any]:
    """What a flight's ``meta["transitions"]`` says of one planned move."""
    note = {"to": to, "method": move.method, "duration_s": move.duration_s}
    for key in ("chosen_because", "min_separation_m"):
        if key in move.meta:
            note[key] = move.meta[key]
    return note


def landing(here: np.ndarray, over_home: np.ndarray, limits: DroneLimits, method: str,
            **options: Any) -> list[Plan]:
    """``[back, down]``: a transition from ``here`` (N, 3) to ``over_home`` (the home grid at
    the climb altitude) planned with ``method``, then every drone straight down together."""
    back = plan_transition(method, here, over_home, limits, **options)
    return [back, vertical_move(back.ends, 0.0, limits, "landing")]


def flight_plan(plan: Plan, *, method: str = DEFAULT_METHOD,
                grid_spacing_m: float = HOME_SPACING_M,
                climb_altitude_m: float = CLIMB_ALTITUDE_M, **options: Any) -> Plan:
    """``plan`` made flyable from the ground: takeoff from the home grid to the climb
    altitude, a move (planned with ``method`` and ``options``, default ``auto``, which keeps
    the scoring's separation) to the plan's start, the plan, the :func:`landing` (same method);
    ``targets`` become the landing places. Drones are renumbered so that grid drone ``k``
    flies the plan path the lead-in's assignment gave it (the drones are interchangeable)."""
    limits = plan.limits
    takeoff = vertical_move(ground_grid(plan.n_drones, grid_spacing_m), climb_altitude_m,
                            limits, "takeoff")
    lead_in = plan_transition(method, takeoff.ends, plan.starts, limits, **options)
    flown = plan.permuted(np.asarray(lead_in.meta["goal_of"]))
    back, down = landing(flown.ends, takeoff.ends, limits, method, **options)
    whole = concatenate([takeoff, lead_in, flown, back, down])
    whole.targets = down.ends
    whole.method = plan.method
    begins = takeoff.duration_s + lead_in.duration_s
    whole.meta = {"flight_of": plan.meta, "plan_starts_at_s": begins,
                  "plan_ends_at_s": begins + plan.duration_s,
                  "transitions": [transition_note("plan start", lead_in),
                                  transition_note("home grid", back)]}
    return whole


class LedKeyframe(BaseModel):
    """A colour change ``t_s`` seconds after the step's formation is reached.

    ``color`` None means the formation's own colours.
    """

    model_config = ConfigDict(extra="forbid")

    t_s: float = Field(0.0, ge=0)
    color: tuple[int, int, int] | None = None
    effect: str = "solid"

    def model_post_init(self, _context: Any) -> None:
        if self.effect not in EFFECTS:
            raise ValueError(f"unknown LED effect {self.effect!r}; choose one of "
                             f"{', '.join(EFFECTS)}")
        if self.color is not None and not all(0 <= c <= 255 for c in self.color):
            raise ValueError(f"LED colour {self.color} must be three values in 0..255")


class ShowStep(BaseModel):
    """Fly to ``formation`` (a Formation JSON path) with ``method`` (default the show's), hold
    it ``hold_s`` seconds."""

    model_config = ConfigDict(extra="forbid")

    formation: str
    hold_s: float = Field(2.0, ge=0)
    leds: list[LedKeyframe] = []
    method: str | None = None

    def model_post_init(self, _context: Any) -> None:
        if self.method is not None:  # None: the show's method
            check_method(self.method)


class ShowSpec(BaseModel):
    """A show: formations in order, each held, between takeoff and landing."""

    model_config = ConfigDict(extra="forbid")

    name: str = "show"
    drones: int | None = Field(None, ge=1, description="default: the first formation's size")
    steps: list[ShowStep] = Field(min_length=1)
    method: str = Field(DEFAULT_METHOD, description="method of every transition a step does "
                        "not name")
    landing_method: str = Field(DEFAULT_METHOD, description="method of the move from the last "
                                "formation back over the home grid")
    climb_altitude_m: float = Field(CLIMB_ALTITUDE_M, gt=0)
    grid_spacing_m: float = Field(HOME_SPACING_M, gt=0)
    base_dir: str = Field(".", description="folder formation paths are relative to")

    def model_post_init(self, _context: Any) -> None:
        check_method(self.method)
        check_method(self.landing_method)

    @classmethod
    def load(cls, path: str | Path) -> ShowSpec:
        """Read a show file; ValueError with the problem if it is not a valid one."""
        path = Path(path)
        try:
            raw = json.loads(path.read_text())
        except (OSError, json.JSONDecodeError) as exc:
            raise ValueError(f"cannot read show file {path}: {exc}") from exc
        if not isinstance(raw, dict):
            raise ValueError(f"{path}: a show file is a JSON object with 'steps'")
        if "points" in raw and "steps" not in raw:
            raise ValueError(f"{path} is a formation, not a show file: give two formations "
                             "(START TARGET) or a show file with 'steps'")
        raw.setdefault("base_dir", str(path.parent))
        try:
            return cls.model_validate(raw)
        except ValidationError as exc:
            problems = "; ".join(f"{'.'.join(str(p) for p in e['loc'])}: {e['msg']}"
                                 for e in exc.errors())
            raise ValueError(f"{path} is not a valid show file: {problems}") from None

    def formations(self) -> list[Formation]:
        """Load every step's formation (paths relative to ``base_dir``)."""
        return [load_formation(Path(self.base_dir) / step.formation) for step in self.steps]


def plan_show(show: ShowSpec | str | Path, method: str | None = None,
              limits: DroneLimits | None = None, **options: Any) -> Plan:
    """Plan a whole show (see the module docstring) and return it as one Plan.

    ``method`` overrides the show's default (a step's own ``method`` wins over both; the
    landing keeps ``landing_method``); ``options`` go to every transition (e.g. ``d_safe_m``).
    The plan's ``targets`` are the landing places; ``meta["formation_times_s"]`` lists when
    each formation is reached, ``meta["transitions"]`` how each move was planned.
    """
    spec = show if isinstance(show, ShowSpec) else ShowSpec.load(show)
    limits = limits or DroneLimits()
    formations = spec.formations()
    n = spec.drones or len(formations[0])
    takeoff = vertical_move(ground_grid(n, spec.grid_spacing_m), spec.climb_altitude_m, limits,
                            "takeoff")
    parts, t_now, here = [takeoff], takeoff.duration_s, takeoff.ends
    colors = np.full((n, 3), WHITE, dtype=np.uint8)
    keys: list[tuple[float, np.ndarray, str]] = [(0.0, colors, "solid")]
    arrivals, notes = [], []
    for step, formation in zip(spec.steps, formations, strict=True):
        move = plan_transition(step.method or method or spec.method, here, formation.points,
                               limits, **options)
        notes.append(transition_note(formation.name, move))
        t_now += move.duration_s
        arrivals.append(t_now)
        goal_of = np.asarray(move.meta["goal_of"])
        colors = np.where((goal_of >= 0)[:, None], formation.colors[np.maximum(goal_of, 0)],
                          colors)
        keys.append((t_now, colors, "solid"))
        for key in step.leds:
            shown = colors if key.color is None else np.broadcast_to(key.color, (n, 3))
            keys.append((t_now + key.t_s, shown, key.effect))
        parts.append(move)
        if step.hold_s > 0:
            parts.append(hold(move.ends, step.hold_s, limits))
            t_now += step.hold_s
        here = move.ends
    back, down = landing(here, takeoff.ends, limits, spec.landing_method, **options)
    notes.append(transition_note("home grid", back))
    keys.append((t_now + back.duration_s, np.full((n, 3), WHITE, dtype=np.uint8), "solid"))
    whole = concatenate([*parts, back, down])
    keys.sort(key=lambda k: k[0])
    whole = whole.with_leds(np.array([k[0] for k in keys]), np.stack([k[1] for k in keys]),
                            tuple(k[2] for k in keys))
    whole.targets = down.ends
    whole.method = "+".join(dict.fromkeys(note["method"] for note in notes))
    whole.meta = {"show": spec.name, "formation_times_s": arrivals,
                  "formations": [f.name for f in formations], "transitions": notes}
    return whole
