"""Open a browser viewer that plays a recording back (``showlab view``)."""

from __future__ import annotations

import numpy as np
import viser

from planner.limits import ScoringParams
from planner.recording import Recording
from server.viewer.cameras import ShowBounds
from server.viewer.figures import ShowFigures, score
from server.viewer.servers import DEFAULT_HOST, DEFAULT_PORT, start_server
from server.viewer.session import ViewerSession, geofence_of
from server.viewer.sources import RecordingSource


def show_bounds(recording: Recording) -> ShowBounds:
    """Everything the show occupies: all positions over time and the targets."""
    pts = recording.pos.reshape(-1, 3)
    if recording.targets is not None:
        pts = np.concatenate([pts, recording.targets.astype(np.float32)])
    return ShowBounds.of(pts)


def open_playback(recording: Recording, params: ScoringParams | None = None,
                  figures: ShowFigures | None = None, *, host: str = DEFAULT_HOST,
                  port: int = DEFAULT_PORT, server: viser.ViserServer | None = None
                  ) -> ViewerSession:
    """Serve a viewer playing ``recording``; scores it with :mod:`planner.report` unless
    ``figures`` are given. Returns the running session (``close()`` it when done)."""
    params = params or ScoringParams()
    figures = figures if figures is not None else score(recording, params)
    server = server or start_server(host, port)
    return ViewerSession(server, RecordingSource(recording), show_bounds(recording), params,
                         geofence_of(recording.meta), recording.targets, figures)
