"""Open whatever the student points ``showlab view`` at, told apart by content, not by name:

* a recording ``.npz`` (:meth:`planner.recording.Recording.save`) or its JSON form;
* a plan JSON (``"format": "showlab-plan"``), sampled with ``Plan.to_recording()``;
* a formation JSON (``name``, ``points``, ``colors``), shown as one still frame.
"""

from __future__ import annotations

import json
import zipfile
from pathlib import Path
from typing import Any

import numpy as np

from planner.formations.base import Formation
from planner.recording import DroneState, Recording
from planner.trajectories.plan import PLAN_FORMAT, Plan


def formation_recording(formation: Formation) -> Recording:
    """A formation as a one-sample recording: every drone flying at its point, lit."""
    n = len(formation)
    return Recording(
        t=np.zeros(1), pos=formation.points[None], vel=np.zeros((1, n, 3)),
        led=formation.colors[None], state=np.full((1, n), DroneState.FLYING, np.uint8),
        meta={"source": "formation", "name": formation.name})


def _formation_from_json(d: dict[str, Any]) -> Formation:
    return Formation(name=str(d.get("name", "formation")), points=np.asarray(d["points"]),
                     colors=np.asarray(d["colors"]))


def recording_from_json(d: Any, path: Path) -> Recording:
    """Tell a recording, plan or formation JSON document apart and turn it into a recording."""
    if not isinstance(d, dict):
        raise ValueError(f"{path}: expected a JSON object (recording, plan or formation)")
    if d.get("format") == PLAN_FORMAT:
        return Plan.from_json_dict(d).to_recording()
    if {"t", "pos", "led", "state"} <= d.keys():
        return Recording.from_json_dict(d)
    if {"points", "colors"} <= d.keys():
        return formation_recording(_formation_from_json(d))
    raise ValueError(
        f"{path} is neither a recording, a plan (\"format\": {PLAN_FORMAT!r}) nor a formation "
        f"(\"points\" and \"colors\"); its keys are {sorted(d)[:8]}")


def load_show(path: str | Path) -> Recording:
    """Read a recording, plan or formation file as a recording; ValueError naming the file if
    it is none of them."""
    path = Path(path)
    if not path.is_file():
        raise ValueError(f"{path}: no such file")
    if zipfile.is_zipfile(path):
        return Recording.load(path)
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ValueError(f"{path} is not a recording (.npz) nor a JSON plan or formation: "
                         f"{exc}") from exc
    return recording_from_json(doc, path)
