"""Every live session watchable at ``/sessions/{id}/view``: :class:`SessionViews`, a listener of
the live-session registry (``server.sessions.registry.SessionRegistry.listeners``).

- **opened**: the session's show is registered with the watch registry, its frames read from
  the session's frame hub (:meth:`WatchedShow.of_hub`; nothing runs until the first watcher).
  The owner, the staff of the session's courses and admins may watch, or anyone with a watch
  link. A scenario session is drawn against its assignment's scoring parameters.
- **ended**: a session that kept its recording switches its window to playback of that
  recording and its report (as ``showlab run --view`` does); one that kept nothing has no
  playback to offer, so its view closes.
- **forgotten** (the session left the recent list): its view goes too.

Sessions are duck-typed (``id``, ``owner_id``, ``course_ids``, ``n_drones``, ``hub``,
``show.config``, ``show.assignment``, ``recording_path``, ``report_path``), so this package does
not import the sessions.
"""

from __future__ import annotations

import logging

from planner.limits import ScoringParams
from server.watch.registry import WatchRegistry
from server.watch.show import WatchedShow

log = logging.getLogger("showlab.watch")


class SessionViews:
    """Keeps the watch registry of ``app_state`` (``app.state.watch``, read at each call) in
    step with the live sessions."""

    def __init__(self, app_state) -> None:
        self._app_state = app_state

    @property
    def registry(self) -> WatchRegistry:
        return self._app_state.watch

    def opened(self, session) -> None:
        assignment = session.show.assignment
        params = assignment.spec.scoring_params() if assignment is not None else ScoringParams()
        self.registry.register(WatchedShow.of_hub(
            session.id, session.hub, n_drones=session.n_drones, owner_id=session.owner_id,
            course_ids=session.course_ids, params=params,
            geofence=session.show.config.geofence,
            obstacles=session.show.config.world_obstacles))

    def ended(self, session) -> None:
        host = self.registry.get(session.id)
        if host is None:
            return
        if session.recording_path is None:
            self.registry.unregister(session.id)
            return
        from planner.recording import Recording
        from planner.report import Report

        try:
            report = (Report.model_validate_json(session.report_path.read_text())
                      if session.report_path is not None else None)
            host.end(Recording.load(session.recording_path), report)
        except (OSError, ValueError):
            log.exception("session %s: its kept show cannot be played back", session.id)
            self.registry.unregister(session.id)

    def forgotten(self, session) -> None:
        self.registry.unregister(session.id)
