"""What show a live session flies: an ``OpenSession`` made into an ``EngineConfig``.

A free show reads the script's ``SHOWLAB_*`` simulator variables and explicit settings exactly
as the embedded simulator does (:meth:`server.sim.config.EngineConfig.from_env`); an
assignment's scenario takes the assignment's own engine config for it, as the grader does,
so a live flight of a scenario is the flight the grader would make of the same script.
"""

from __future__ import annotations

from dataclasses import dataclass

from sqlalchemy.orm import Session as DbSession

from client_api.protocol import OpenSession
from server.accounts.assignments import visible_assignment
from server.accounts.courses import is_staff
from server.assignments.overrides import course_assignment
from server.db.models import User
from server.grading.loader import Catalogue
from server.sim.config import EngineConfig

#: The simulator's variable for the show's time limit.
TIME_LIMIT_VARIABLE = "SHOWLAB_TIME_LIMIT"
#: The EngineConfig fields a script may set for a free show.
FREE_SETTINGS = frozenset({"n_drones", "seed", "fidelity", "link", "time_limit_s"})


class ShowRefused(Exception):
    """The OpenSession does not name a show this user may fly; ``kind`` is the ReplyError
    kind (``ValueError``: bad settings, as embedded; ``protocol``: no such scenario)."""

    def __init__(self, message: str, kind: str = "protocol") -> None:
        super().__init__(message)
        self.kind = kind


@dataclass(frozen=True)
class LiveShow:
    config: EngineConfig
    #: The course whose staff see the session (an assignment's), or None (a free show:
    #: the owner's courses).
    course_id: int | None = None
    #: The loaded assignment and scenario name of a scenario session (for scoring), or None.
    assignment: object | None = None
    scenario: str | None = None


def live_show(db: DbSession, catalogue: Catalogue, user: User, opening: OpenSession,
              max_show_s: float) -> LiveShow:
    """The show ``opening`` asks for, paced at its speed (ShowRefused if it cannot be). A free
    show that sets no time limit gets the simulator's default cut to ``max_show_s``."""
    show = (_scenario_show(db, catalogue, user, opening) if opening.assignment is not None
            else _free_show(opening, max_show_s))
    factor = opening.speed if opening.speed > 0 else None
    return LiveShow(show.config.model_copy(update={"realtime_factor": factor}),
                    show.course_id, show.assignment, show.scenario)


def _free_show(opening: OpenSession, max_show_s: float) -> LiveShow:
    if opening.scenario is not None:
        raise ShowRefused("a scenario needs its assignment: set SHOWLAB_ASSIGNMENT (the id) "
                          "with SHOWLAB_SCENARIO")
    unknown = sorted(set(opening.settings) - FREE_SETTINGS)
    if unknown:
        raise ShowRefused(f"a live show cannot set {', '.join(unknown)}; it may set "
                          f"{', '.join(sorted(FREE_SETTINGS))}", "ValueError")
    try:
        config = EngineConfig.from_env(opening.environment, **opening.settings)
    except ValueError as exc:
        raise ShowRefused(str(exc), "ValueError") from None
    if "time_limit_s" not in opening.settings and TIME_LIMIT_VARIABLE not in opening.environment:
        config = config.model_copy(update={"time_limit_s": min(config.time_limit_s, max_show_s)})
    return LiveShow(config)


def _scenario_show(db: DbSession, catalogue: Catalogue, user: User, opening: OpenSession
                   ) -> LiveShow:
    row, role = visible_assignment(db, user, opening.assignment)  # NotFound: not theirs
    if opening.environment or opening.settings:
        raise ShowRefused(f"assignment {row.id}'s scenarios fix the drones, seed and link; "
                          "unset SHOWLAB_DRONES, SHOWLAB_SEED, ... (or the arguments) to fly one",
                          "ValueError")
    allowed = [s["name"] for s in row.spec["scenarios"]
               if s["kind"] == "validation" or is_staff(user, role)]
    if opening.scenario not in allowed:
        raise ShowRefused(f"assignment {row.id} has no scenario {opening.scenario!r} you may "
                          f"fly live; its validation scenarios: {', '.join(allowed) or 'none'}")
    loaded = course_assignment(catalogue, row)  # the course's edit of the spec, if any
    if loaded is None:
        raise ShowRefused(f"assignment {row.id} ({row.slug}) is not loaded on the server; "
                          "ask your instructor")
    scenario = next((s for s in loaded.spec.scenarios if s.name == opening.scenario), None)
    if scenario is None:
        raise ShowRefused(f"assignment {row.id}'s scenario {opening.scenario!r} is not in its "
                          "loaded folder on the server; ask your instructor")
    return LiveShow(loaded.spec.engine_config(scenario), row.course_id, loaded, scenario.name)
