"""The live view: a browser window on a running simulation, kept for playback afterwards.

Wiring (what ``showlab run --view`` does)::

    live = LiveView(engine.n_drones, port=8080, obstacles=engine.config.world_obstacles)
    engine.add_frame_listener(live.on_frame)     # called at the record rate, on the sim thread
    live.wait_for_client()                       # the show starts when someone looks
    recording = engine.finish()
    live.switch_to_playback(recording, build_report(recording))
    live.serve_forever()                         # until Ctrl+C

The show's obstacles (``obstacles``, as the engine's ``config.world_obstacles`` lists them) are
drawn from the start; the moving ones follow each frame's show time (``frame.t_s``), as in
playback (:class:`~server.viewer.obstacles.ObstacleLayer`).

A live show is watched from its start: the run waits for the first browser before the script
starts (``wait_for_client``), so nobody opens the page onto a show already over. Browsers that
join later see it live from where it is; after the run, the same window plays it back.

``on_frame`` only copies the frame (O(N), microseconds) and returns: the simulation never waits
for the browser. A separate paced thread (:class:`~server.viewer.session.ViewerSession`) pushes
the latest frame to viser at ``update_hz`` and drops frames in between when the sim runs faster.

The seam for a course server: everything a live show needs is ``on_frame(frame)`` plus a viser
server. :mod:`server.watch` opens one on a free loopback port (``port=0``) per watched show and
reverse-proxies ``/sessions/{id}/view`` (HTTP + WebSocket) to it after checking the caller
(docs/live-view.md); frames can reach ``on_frame`` from another process through any queue,
since a frame is four plain arrays.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
import viser

from planner.limits import Geofence, ScoringParams
from planner.obstacles import Cylinder, Sphere
from planner.recording import Recording
from planner.report import Report
from server.viewer.cameras import ShowBounds
from server.viewer.figures import figures_from_report
from server.viewer.playback import show_bounds
from server.viewer.servers import DEFAULT_HOST, DEFAULT_PORT, start_server
from server.viewer.session import ViewerSession
from server.viewer.sources import LiveSource

#: Box the live scene is laid out for (ground grid, drone size) and the camera frames before
#: the first frame shows where the drones are, metres.
INITIAL_LIVE_BOUNDS = ShowBounds(np.array([-15.0, -15.0, 0.0]), np.array([15.0, 15.0, 25.0]))
#: Smallest half-size per axis of the box the live camera frames, metres (drones on their home
#: grid are not framed as tightly as a close-up).
LIVE_MIN_HALF_M = 4.0


class LiveView:
    """A viewer fed frame by frame; see the module docstring for the wiring and the seam."""

    def __init__(self, n_drones: int, *, port: int = DEFAULT_PORT, host: str = DEFAULT_HOST,
                 params: ScoringParams | None = None, geofence: Geofence | None = None,
                 server: viser.ViserServer | None = None, update_hz: float = 25.0,
                 obstacles: Sequence[Cylinder | Sphere] = ()) -> None:
        self.params = params or ScoringParams()
        self._source = LiveSource(n_drones)
        self.session = ViewerSession(server or start_server(host, port), self._source,
                                     INITIAL_LIVE_BOUNDS, self.params, geofence or Geofence(),
                                     update_hz=update_hz, obstacles=tuple(obstacles))
        self._bounds_seen: ShowBounds | None = None

    @property
    def server(self) -> viser.ViserServer:
        return self.session.server

    @property
    def port(self) -> int:
        return int(self.server.get_port())

    def on_frame(self, frame: Any) -> None:
        """Take one engine frame (``t_s``, ``pos`` (N,3), ``led`` (N,3) u8, ``state`` (N,) u8).
        Cheap and non-blocking; call it from the simulation thread."""
        self._source.push(frame)
        self._grow_bounds(np.asarray(frame.pos, dtype=np.float64))

    def _grow_bounds(self, pos: np.ndarray) -> None:
        """Widen the box the camera frames to every position seen so far (the default camera
        follows it while the show spreads out)."""
        lo, hi = pos.min(axis=0), pos.max(axis=0)
        seen = self._bounds_seen
        if seen is not None and np.all(lo >= seen.lo) and np.all(hi <= seen.hi):
            return
        self._bounds_seen = ShowBounds(lo, hi) if seen is None else seen.union(
            ShowBounds(lo, hi))
        self.session.scene.bounds = ShowBounds.of(
            np.stack([self._bounds_seen.lo, self._bounds_seen.hi]), LIVE_MIN_HALF_M)

    def wait_for_client(self, timeout_s: float | None = None) -> bool:
        """Block until a browser has connected (True) or ``timeout_s`` passed (False)."""
        return self.session.wait_for_client(timeout_s)

    def switch_to_playback(self, recording: Recording, report: Report | None = None) -> None:
        """Keep the window: play ``recording`` back (scored by ``report`` if given)."""
        figures = None if report is None else figures_from_report(recording, report,
                                                                  self.params)
        self.session.scene.bounds = show_bounds(recording)
        self.session.play_recording(recording, figures)

    def serve_forever(self) -> None:
        """Block until :meth:`close` or Ctrl+C."""
        try:
            self.session.wait()
        except KeyboardInterrupt:
            pass
        finally:
            self.close()

    def close(self) -> None:
        self.session.close()
