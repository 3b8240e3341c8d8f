"""Formation JSON files: ``{"format": "showlab-formation", "version": 1, "name",
"points": [[x, y, z], ...] (metres), "colors": [[r, g, b], ...]}``; files without the format tag
but with ``points`` and ``colors`` are read too. Writers are atomic.

The bottom of the file layer: it imports no planner module that plans or plays shows, so
:mod:`planner.trajectories` reads formations here while :mod:`planner.io` (exports, any show)
reads plans.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from planner.atomic import write_atomic
from planner.formations.base import Formation

FORMATION_FORMAT, FORMATION_VERSION = "showlab-formation", 1


def read_json(path: Path, what: str) -> Any:
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ValueError(f"{path} is not a {what} JSON file: {exc}") from exc


def formation_to_json_dict(f: Formation) -> dict[str, Any]:
    return {"format": FORMATION_FORMAT, "version": FORMATION_VERSION, "name": f.name,
            "points": f.points.tolist(), "colors": f.colors.tolist()}


def formation_from_json_dict(d: Any) -> Formation:
    if not isinstance(d, dict) or not {"points", "colors"} <= d.keys():
        raise ValueError("a formation JSON object needs \"points\" and \"colors\"")
    if d.get("format", FORMATION_FORMAT) != FORMATION_FORMAT:
        raise ValueError(f"not a formation: format {d.get('format')!r}")
    if d.get("version", FORMATION_VERSION) != FORMATION_VERSION:
        raise ValueError(f"formation version {d.get('version')!r} is not supported "
                         f"(this Showlab reads version {FORMATION_VERSION})")
    return Formation(str(d.get("name", "formation")), np.asarray(d["points"], dtype=np.float64),
                     np.asarray(d["colors"]))


def save_formation(f: Formation, path: str | Path) -> Path:
    """Write a formation as JSON (atomically)."""
    text = json.dumps(formation_to_json_dict(f))
    return write_atomic(Path(path), lambda p: p.write_text(text, encoding="utf-8"))


def load_formation(path: str | Path) -> Formation:
    """Read a formation JSON file; ValueError naming the file if it is not one."""
    path = Path(path)
    doc = read_json(path, "formation")
    try:
        return formation_from_json_dict(doc)
    except (ValueError, TypeError) as exc:
        raise ValueError(f"{path}: {exc}") from exc
