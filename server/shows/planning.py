"""Planning a builder show with the machinery of ``showlab plan``: the planner's
``plan_show`` (takeoff from the home grid, each formation reached with its method and held, the
landing), the group LED keyframes of :mod:`server.shows.spec` on top (a colour and an effect
per group: per-drone effects in the plan), the plan sampled at
25 Hz and scored by ``build_report``, and the client_api script that flies it.

``write_outputs`` writes every file a planned show offers (``OUTPUTS``) into a folder through a
staging folder renamed at the end, so a failure leaves no half-written set. Pure planner work:
no database.
"""

from __future__ import annotations

import json
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from planner.formation_files import save_formation
from planner.formations import Formation
from planner.io import export_skybrush_csv
from planner.leds import EFFECTS
from planner.limits import ScoringParams
from planner.recording import Recording
from planner.report import Report, build_report
from planner.risk import required_separation_m
from planner.trajectories.plan import Plan
from planner.trajectories.script import flyable, script_text
from planner.trajectories.show import ShowSpec, ShowStep, plan_show
from server.shows.spec import Group, ShowIn

RATE_HZ = 25.0
#: The 3D preview's sample rate, Hz (positions to the centimetre).
PREVIEW_HZ = 5.0
#: name -> media type of every file of a planned show.
OUTPUTS = {"plan.json": "application/json", "recording.npz": "application/octet-stream",
           "report.json": "application/json", "show.py": "text/x-python",
           "skybrush.zip": "application/zip", "preview.json": "application/json"}


@dataclass(frozen=True)
class Planned:
    plan: Plan
    recording: Recording
    report: Report
    script: str


def group_mask(points: np.ndarray, group: Group | None) -> np.ndarray:
    """(N,) bool: the drones at ``points`` (N, 3) in ``group`` (every one for None). Drones
    on a cut (to the millimetre) belong to the slice above it."""
    if group is None:
        return np.ones(len(points), dtype=bool)
    c = np.round(points[:, "xyz".index(group.axis)], 3)
    span = float(np.ptp(c))
    part = np.zeros(len(c), dtype=np.int64) if span == 0 else \
        np.minimum(((c - c.min()) / span * group.parts).astype(np.int64), group.parts - 1)
    return part == group.part


def with_keyframes(plan: Plan, spec: ShowIn) -> Plan:
    """``plan`` (from ``plan_show``, without step LEDs) with each step's keyframes: from the
    colours and effects the drones had on reaching the formation, a keyframe sets its group's
    colour (each drone's formation colour when ``color`` is None) and effect; the other drones
    keep theirs. Each keyframe of the plan carries every drone's colour and effect."""
    times, colors = [plan.led_times], [plan.led_colors]
    effects: list[str | tuple[str, ...]] = list(plan.led_effects)
    arrivals = plan.meta["formation_times_s"]
    codes = plan.effect_codes()
    for step, t_arrive in zip(spec.steps, arrivals, strict=True):
        if not step.leds:
            continue
        at = int(np.searchsorted(plan.led_times, t_arrive, side="right")) - 1
        own = plan.led_colors[at]
        where = plan.state_at(np.array([t_arrive]))[0][0]
        shown, fx = own.copy(), np.array(EFFECTS)[codes[at]]
        for key in sorted(step.leds, key=lambda k: k.t_s):
            mask = group_mask(where, key.group)
            shown, fx = shown.copy(), fx.copy()
            shown[mask] = own[mask] if key.color is None else key.color
            fx[mask] = key.effect
            times.append(np.array([t_arrive + key.t_s]))
            colors.append(shown[None])
            effects.append(tuple(fx.tolist()))
    t = np.concatenate(times)
    order = np.argsort(t, kind="stable")
    return plan.with_leds(t[order], np.concatenate(colors)[order],
                          tuple(effects[k] for k in order))


def options(spec: ShowIn) -> dict[str, Any]:
    """The transition options of every move (``showlab plan``'s), the defaults left out."""
    given = spec.settings.model_dump(exclude_none=True)
    keep = given.pop("keep_m", None)
    return {"d_safe_m": keep if keep is not None else required_separation_m(ScoringParams()),
            **given}


def plan_builder(spec: ShowIn, formations: list[Formation]) -> Planned:
    """Plan, sample, score and script the show (``formations``: one per step, in order).
    ValueError with the planner's message when the show cannot be planned."""
    with tempfile.TemporaryDirectory(prefix="showlab-show-") as tmp:
        steps = []
        for k, (step, formation) in enumerate(zip(spec.steps, formations, strict=True)):
            save_formation(formation, Path(tmp) / f"step{k}.json")
            steps.append(ShowStep(formation=f"step{k}.json", hold_s=step.hold_s,
                                  method=step.method))
        show = ShowSpec(name=spec.name, steps=steps, method=spec.method,
                        landing_method=spec.landing_method, base_dir=tmp)
        made = plan_show(show, **options(spec))
    made = with_keyframes(made, spec)
    recording = made.sample(RATE_HZ)
    return Planned(made, recording, build_report(recording, ScoringParams()),
                   script_text(flyable(made)))


def preview_document(plan: Plan) -> dict[str, Any]:
    """What the 3D preview plays, at :data:`PREVIEW_HZ`: ``t`` (T,) s, and flattened in
    (T, N, 3) order ``pos`` m to the centimetre and ``led`` 0..255 as shown."""
    rec = plan.sample(PREVIEW_HZ)
    return {"t": np.round(rec.t, 3).tolist(), "pos": np.round(rec.pos, 2).ravel().tolist(),
            "led": rec.led.ravel().tolist(), "n_drones": plan.n_drones,
            "formation_times_s": plan.meta.get("formation_times_s", [])}


def write_outputs(planned: Planned, folder: Path) -> None:
    """Write every file of :data:`OUTPUTS` into ``folder`` (made if needed), all or none."""
    folder.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(dir=folder, prefix=".staging-") as tmp:
        staging = Path(tmp)
        planned.plan.save(staging / "plan.json")
        planned.recording.save(staging / "recording.npz")
        planned.report.write(staging / "report.json")
        (staging / "show.py").write_text(planned.script)
        export_skybrush_csv(planned.recording, staging / "skybrush.zip")
        (staging / "preview.json").write_text(json.dumps(preview_document(planned.plan)))
        for name in OUTPUTS:
            (staging / name).replace(folder / name)
