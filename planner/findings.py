"""What went wrong in a show, for people and for a grader: the script's outcome and warnings.

Everything here is read from the :class:`~planner.recording.Recording` alone (its meta, states
and events) plus the flight metrics computed from it, so scoring a saved recording later
(``showlab score``) says exactly what ``showlab run`` said.

``recording.meta["script"]`` is written by the script runner as
``{"name": "show.py", "outcome": "ok" | "error" | "timeout" | "time_limit", "message": str|None}``;
recordings saved before that hold ``meta["script"] = "show.py"`` and
``meta["script_outcome"] = "ok" | "Type: message"``, which read as the same thing.  A recording
without ``meta["script"]`` (a sampled plan) has no script outcome.

Warning codes, in the order they are listed (most serious first): see :data:`WARNING_CODES`.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass
from enum import StrEnum
from typing import Any

import numpy as np

from planner.envelope import Envelope, LimitCheck
from planner.recording import DroneState, EventKind, Recording


class Outcome(StrEnum):
    """How a script ended: ran to its end; raised (or exited non-zero); stopped by a wall-clock
    limit; stopped by the show's time limit (simulated seconds)."""

    OK = "ok"
    ERROR = "error"
    TIMEOUT = "timeout"
    TIME_LIMIT = "time_limit"


#: Every warning code and what it means.
WARNING_CODES = {
    "script_error": "the script stopped with an error or was stopped for running too long",
    "time_limit": "the show reached its time limit",
    "collision": "drones collided",
    "crashed": "drones ended the show crashed",
    "not_landed": "drones were neither landed nor crashed at the end of the show",
    "auto_landed": "the show landed drones itself after the script stopped",
    "failsafe": "drones went into failsafe (hover, then land) after losing the link",
    "link_lost": "drones heard nothing from the ground station for longer than the timeout",
    "commands_failed": "commands were given up after the link's retry limit",
    "geofence": "drones left the geofence",
    "limits_exceeded": "drones flew faster or accelerated harder than their limits allow",
}


@dataclass(frozen=True)
class ScriptOutcome:
    """How the script that flew the show ended; ``message`` is None when it ended well."""

    name: str | None
    outcome: Outcome
    message: str | None

    def to_meta(self) -> dict[str, Any]:
        """What a script runner stores as ``recording.meta["script"]``."""
        return {"name": self.name, "outcome": Outcome(self.outcome).value,
                "message": self.message}


@dataclass(frozen=True)
class Finding:
    """One warning: its code (a key of :data:`WARNING_CODES`), a sentence, the drones."""

    code: str
    message: str
    drones: list[int]


def script_outcome(meta: dict[str, Any]) -> ScriptOutcome | None:
    """The script outcome stored in a recording's meta (either form), None without one."""
    script = meta.get("script")
    if script is None:
        return None
    if isinstance(script, dict):
        outcome = script.get("outcome", "ok")
        if outcome not in tuple(Outcome):
            raise ValueError(f"recording meta: unknown script outcome {outcome!r}")
        return ScriptOutcome(script.get("name"), Outcome(outcome), script.get("message"))
    old = meta.get("script_outcome", "ok")
    return ScriptOutcome(str(script), Outcome.OK if old == "ok" else Outcome.ERROR,
                         None if old == "ok" else str(old))


def id_list(ids: Iterable[int], show: int = 10) -> str:
    """``"3"`` / ``"1, 2 and 5"``: the first ``show`` ids, then how many in all."""
    ids = [str(i) for i in ids]
    if len(ids) > show:
        return f"{', '.join(ids[:show])}, ... ({len(ids)} in all)"
    return ids[0] if len(ids) == 1 else f"{', '.join(ids[:-1])} and {ids[-1]}"


def ids_text(ids: Iterable[int], show: int = 10) -> str:
    """``"drone 3"`` / ``"drones 1, 2 and 5"`` (see :func:`id_list`)."""
    ids = list(ids)
    return f"{'drone' if len(ids) == 1 else 'drones'} {id_list(ids, show)}"


def _drones_of(recording: Recording, kind: str) -> list[int]:
    return sorted({d for e in recording.events_of(kind) for d in e.drones})


def _script_findings(script: ScriptOutcome | None, recording: Recording) -> list[Finding]:
    out = []
    if script is not None and script.outcome in ("error", "timeout"):
        what = "stopped with an error" if script.outcome == "error" else \
            "was stopped for running too long"
        out.append(Finding("script_error", f"the script {what}: {script.message}"
                           if script.message else f"the script {what}", []))
    limit = recording.events_of(EventKind.TIME_LIMIT)
    if limit or (script is not None and script.outcome == "time_limit"):
        seconds = limit[0].data.get("time_limit_s") if limit else None
        out.append(Finding("time_limit", "the show reached its time limit"
                           + (f" of {seconds:g} s" if seconds is not None else "")
                           + "; raise the limit or make the show shorter", []))
    return out


def _fate_findings(recording: Recording, script: ScriptOutcome | None) -> list[Finding]:
    out = []
    pairs = sorted({tuple(sorted(e.drones[:2])) for e in recording.events_of(EventKind.COLLISION)})
    if pairs:
        text = ", ".join(f"{i} and {j}" for i, j in pairs[:10])
        out.append(Finding("collision", f"{len(pairs)} pair{'s' if len(pairs) > 1 else ''} of "
                           f"drones collided ({text}{', ...' if len(pairs) > 10 else ''})",
                           sorted({d for p in pairs for d in p})))
    crashed = recording.crashed_ids()
    if crashed:
        out.append(Finding("crashed", f"{ids_text(crashed)} ended the show crashed", crashed))
    last = recording.state[-1]
    flying = [int(i) for i in np.flatnonzero((last != DroneState.LANDED)
                                             & (last != DroneState.CRASHED))]
    if flying:
        hint = " (did the script call land()?)" if script is not None else ""
        out.append(Finding("not_landed", f"{ids_text(flying)} still in the air at the end of "
                           f"the show{hint}", flying))
    landed = _drones_of(recording, EventKind.AUTO_LAND)
    if landed:
        out.append(Finding("auto_landed", f"the show landed {ids_text(landed)} itself after "
                           "the script stopped", landed))
    return out


def _link_findings(recording: Recording) -> list[Finding]:
    out = []
    failsafe = _drones_of(recording, EventKind.FAILSAFE)
    if failsafe:
        out.append(Finding("failsafe", f"{ids_text(failsafe)} went into failsafe (hover, then "
                           "land) after losing the link", failsafe))
    lost = _drones_of(recording, EventKind.LINK_LOSS)
    if lost:
        longest = max(float(e.data.get("silent_s", 0.0))
                      for e in recording.events_of(EventKind.LINK_LOSS))
        out.append(Finding("link_lost", f"{ids_text(lost)} heard nothing from the ground "
                           f"station for {longest:.1f} s", lost))
    failed = recording.link.get("failed")
    if failed is not None and failed.sum() > 0:
        who = [int(i) for i in np.flatnonzero(failed > 0)]
        count = int(failed.sum())
        out.append(Finding("commands_failed", f"{count} command{'s' if count > 1 else ''} to "
                           f"{ids_text(who)} {'were' if count > 1 else 'was'} given up after "
                           "the link's retry limit", who))
    fence = _drones_of(recording, EventKind.GEOFENCE_BREACH)
    if fence:
        out.append(Finding("geofence", f"{ids_text(fence)} left the geofence", fence))
    return out


def _limit_finding(check: LimitCheck) -> Finding:
    return Finding("limits_exceeded",
                   f"{check.name} reached {check.peak:.3g} {check.unit}, "
                   f"{check.peak / check.limit:.3g}x the limit of {check.limit:g} {check.unit} "
                   f"(at most {check.allowed / check.limit:g}x passes; "
                   f"{ids_text(check.offenders)})", check.offenders)


def findings(recording: Recording, envelope: Envelope,
             script: ScriptOutcome | None) -> list[Finding]:
    """Every warning of a show, most serious first (the order of :data:`WARNING_CODES`)."""
    out = (_script_findings(script, recording) + _fate_findings(recording, script)
           + _link_findings(recording)
           + [_limit_finding(c) for c in envelope.checks if not c.ok])
    rank = {code: k for k, code in enumerate(WARNING_CODES)}
    return sorted(out, key=lambda f: rank[f.code])
