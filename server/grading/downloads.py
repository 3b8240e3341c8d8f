"""Show files a finished run keeps for download beside its recording: the Skybrush CSV ZIP
(``skybrush.zip``, :func:`planner.io.export_skybrush_csv`), written atomically.

The 3D playback's scene file (``show.viser``) is not made here: grading may not import the
viewer (tests/test_layers.py), so the pages make it on the first request
(:mod:`server.pages.playback`) and keep it in the same folder.
"""

from __future__ import annotations

import logging
from pathlib import Path

from planner.io import export_skybrush_csv
from planner.recording import Recording

log = logging.getLogger("showlab.queue")
SKYBRUSH_FILE = "skybrush.zip"


def write_downloads(folder: Path, recording: Recording) -> dict[str, str]:
    """Write the run's download files into ``folder``; returns artefact name -> file name.
    A recording Skybrush cannot hold (samples closer than 1 ms) is logged and left out: the
    run is still graded."""
    try:
        export_skybrush_csv(recording, folder / SKYBRUSH_FILE)
    except ValueError as exc:
        log.warning("%s: no Skybrush CSV ZIP: %s", folder, exc)
        return {}
    return {"skybrush": SKYBRUSH_FILE}
