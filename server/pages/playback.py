"""The run page's 3D playback: one scene file per run, one viser client for all runs.

The scene (``runs/<id>/show.viser``, :func:`server.viewer.export.write_scene`) is made from
the run's recording and report on the first request for it and kept (the grading worker may
not import the viewer, see :mod:`server.grading.downloads`). A lock per run makes
concurrent first requests render it once. The viser client build is served from the installed
wheel (:data:`server.viewer.export.CLIENT_BUILD`), never copied per run.

Seeking: the client reads no playback time from its URL and takes no messages from its
parent page; its own playback bar has a time field whose change handler seeks (and pauses).
The iframe is same-origin, so ``web/static/playback.js`` sets that field to a hotspot's time.
"""

from __future__ import annotations

import threading
from pathlib import Path

from planner.recording import Recording
from planner.report import Report
from server.db.models import Run
from server.viewer.export import CLIENT_BUILD, SCENE_FILE, write_scene

_locks: dict[int, threading.Lock] = {}
_locks_guard = threading.Lock()


def _lock(run_id: int) -> threading.Lock:
    with _locks_guard:
        return _locks.setdefault(run_id, threading.Lock())


def scene_file(data_dir: Path, run: Run) -> Path | None:
    """The run's scene file, made now if it is missing; None for a run without a recording
    or a report (not finished, or failed before flying)."""
    recording = (run.artefacts or {}).get("recording")
    if recording is None or run.report is None:
        return None
    path = (data_dir / recording).parent / SCENE_FILE
    if not path.exists():
        with _lock(run.id):
            if not path.exists():
                write_scene(Recording.load(data_dir / recording),
                            Report.model_validate(run.report), path)
    return path


def client_file() -> Path:
    return CLIENT_BUILD
