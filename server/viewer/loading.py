"""Open whatever the student points ``showlab view`` at, told apart by content, not by name:

* a formation JSON (:mod:`planner.io` format, ``points`` and ``colors``), shown as one still
  frame;
* everything :func:`planner.io.load_show` reads: a recording ``.npz`` or JSON, a plan JSON
  (sampled with ``Plan.to_recording()``), a Skybrush CSV ZIP.
"""

from __future__ import annotations

import json
import zipfile
from pathlib import Path
from typing import Any

import numpy as np

from planner import io
from planner.formations.base import Formation
from planner.recording import DroneState, Recording


def formation_recording(formation: Formation) -> Recording:
    """A formation as a one-sample recording: every drone flying at its point, lit."""
    n = len(formation)
    return Recording(
        t=np.zeros(1), pos=formation.points[None], vel=np.zeros((1, n, 3)),
        led=formation.colors[None], state=np.full((1, n), DroneState.FLYING, np.uint8),
        meta={"source": "formation", "name": formation.name})


def _json_object(path: Path) -> dict[str, Any] | None:
    """The file's top-level JSON object, or None if it is not one (zip, binary, a list...)."""
    if zipfile.is_zipfile(path):
        return None
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError):
        return None
    return doc if isinstance(doc, dict) else None


def load_show(path: str | Path) -> Recording:
    """Read a formation, recording, plan or Skybrush file as a recording; ValueError naming
    the file if it is none of them."""
    path = Path(path)
    if not path.is_file():
        raise ValueError(f"{path}: no such file")
    doc = _json_object(path)
    if doc is not None and ({"points", "colors"} <= doc.keys()
                            or doc.get("format") == io.FORMATION_FORMAT):
        try:
            return formation_recording(io.formation_from_json_dict(doc))
        except (ValueError, TypeError) as exc:
            raise ValueError(f"{path}: {exc}") from exc
    try:
        return io.load_show(path)
    except ValueError as exc:
        raise ValueError(f"{exc} (nor a formation: \"points\" and \"colors\")") from exc
