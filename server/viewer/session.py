"""A viewer session: one viser server, its scene and panel, a frame source and a paced loop.

Nothing plays before someone looks: a recording waits paused at its start and plays when the
first browser connects (or on Play); :meth:`ViewerSession.wait_for_client` lets a live run wait
for that browser before the show starts.

The loop runs on its own thread at ``update_hz``: it takes the source's current frame, works out
what the scene shows (:mod:`server.viewer.scene_state`), pushes only what changed, refreshes the
panel at ``panel_hz`` and moves the camera for the orbit/follow presets. It sleeps between
ticks so viser's server thread and the simulation are never starved.
"""

from __future__ import annotations

import logging
import math
import threading
import time

import numpy as np
import viser

from planner.limits import Geofence, ScoringParams
from planner.obstacles import Cylinder, Sphere, obstacles_from_json
from planner.recording import LINK_STATS, DroneState, Recording
from server.viewer import cameras
from server.viewer.cameras import CameraPose, ShowBounds
from server.viewer.figures import ShowFigures
from server.viewer.panel import ViewerPanel
from server.viewer.scene import ShowScene, TimedLayer
from server.viewer.scene_state import (
    ProximityLines,
    airborne,
    min_separation_m,
    pick_drone,
    proximity_lines,
)
from server.viewer.servers import stop_server
from server.viewer.sources import LiveSource, RecordingSource, SceneFrame

log = logging.getLogger(__name__)

#: One full cinematic orbit takes this long (wall time).
ORBIT_PERIOD_S = 40.0
#: Trail length in samples and the stride between them.
TRAIL_FRAMES, TRAIL_STRIDE = 12, 2


def set_initial_camera(server: viser.ViserServer, pose: CameraPose) -> None:
    """Where the camera of a browser that connects (or of a static replay) starts, z up."""
    server.scene.set_up_direction("+z")
    server.initial_camera.position = pose.position
    server.initial_camera.look_at = pose.look_at


def geofence_of(meta: dict) -> Geofence:
    """The recording's geofence (``meta["geofence"]`` with min_xyz/max_xyz) or the default."""
    fence = meta.get("geofence") if isinstance(meta, dict) else None
    return Geofence(**fence) if isinstance(fence, dict) else Geofence()


class ViewerSession:
    """Server + scene + panel + source; see the module docstring. Thread-safe entry points:
    every panel action and :meth:`play_recording` take the session lock. ``obstacles`` are
    drawn for a live source (a recording brings its own, in its meta)."""

    def __init__(self, server: viser.ViserServer, source: RecordingSource | LiveSource,
                 bounds: ShowBounds, params: ScoringParams, geofence: Geofence,
                 targets: np.ndarray | None = None, figures: ShowFigures | None = None,
                 update_hz: float = 25.0, panel_hz: float = 5.0,
                 obstacles: tuple[Cylinder | Sphere, ...] = ()) -> None:
        self.server = server
        self.params = params
        self.source = source
        self.figures = figures
        n = source.recording.n_drones if isinstance(source, RecordingSource) else source.n_drones
        self.n_drones = n
        self.scene = ShowScene(server, n, bounds, geofence, targets)
        self.panel = ViewerPanel(server, self, params, n, self.scene.grid_cell_m)
        #: "show" (the default view, re-aimed while a live show spreads out), "overhead",
        #: "audience", "orbit", "follow" or "free".
        self.camera_mode = "show"
        self.follow_id = 0
        self.selected: int | None = None
        self.hotspot_index = -1
        self._frame: SceneFrame | None = None
        self._lines: ProximityLines | None = None
        self._rendered_key: tuple[int, int] | None = None
        self._generation = 0  # bumps when the source changes, so the same key re-renders
        self._lock = threading.RLock()
        self._period_s = 1.0 / update_hz
        self._panel_period_s = 1.0 / panel_hz
        self._last_panel = 0.0
        self._stop = threading.Event()
        self._closed = False
        self.last_bytes = 0
        #: Set when the first browser has connected.
        self.first_client = threading.Event()
        # Play the recording when the first browser connects, unless a caller drove it first.
        self._autoplay = True
        self._aimed_bounds: ShowBounds | None = None
        self._aim_at_show()
        server.scene.on_click()(self._on_click)
        server.on_client_connect(self._on_connect)
        if isinstance(source, RecordingSource):
            self._enter_playback(source)  # the recording's own obstacles
        else:
            self.scene.set_obstacles(obstacles)
        self._thread = threading.Thread(target=self._loop, name="showlab-viewer", daemon=True)
        self._thread.start()

    # --------------------------------------------------------------- lifecycle
    def wait(self) -> None:
        """Block until :meth:`close` (Ctrl+C raises KeyboardInterrupt out of here)."""
        while not self._stop.wait(0.5):
            pass

    def wait_for_client(self, timeout_s: float | None = None) -> bool:
        """Block until a browser has connected (True) or ``timeout_s`` passed (False); Ctrl+C
        raises KeyboardInterrupt out of here."""
        deadline = None if timeout_s is None else time.monotonic() + timeout_s
        while not self.first_client.wait(0.25):
            if deadline is not None and time.monotonic() >= deadline:
                return False
        return True

    def close(self) -> None:
        """Stop the update loop and the server (idempotent)."""
        if self._closed:
            return
        self._closed = True
        self._stop.set()
        if threading.current_thread() is not self._thread:
            self._thread.join(timeout=2.0)
        stop_server(self.server)

    def play_recording(self, recording: Recording, figures: ShowFigures | None) -> None:
        """Switch (e.g. from live) to playing ``recording`` back in the same window: paused at
        its end if a browser watched it live, else paused at its start until one connects."""
        with self._lock:
            source = RecordingSource(recording)
            if self.first_client.is_set():
                source.clock.seek(recording.t[-1])
            self._autoplay = not self.first_client.is_set()
            self.source = source
            self._enter_playback(source, figures)

    def add_layer(self, layer: TimedLayer) -> None:
        """Add a caller's timed layer to the scene, shown at the current frame's time now and
        moved with every frame after."""
        with self._lock:
            self.scene.add_layer(layer)
            self._rendered_key = None  # the next tick renders the frame again, the layer too

    def _enter_playback(self, source: RecordingSource, figures: ShowFigures | None = None
                        ) -> None:
        self._generation += 1
        self.figures = figures if figures is not None else self.figures
        r = source.recording
        frame_s = 1.0 / r.sample_rate_hz if r.n_samples > 1 else 0.04
        self.panel.enable_timeline(r.t[0], r.t[-1], frame_s)
        self.scene.set_obstacles(obstacles_from_json(r.meta.get("obstacles")),
                                 self.figures.obstacle_hotspots if self.figures else ())
        if self.figures is not None:
            self.panel.set_timeline(self.figures.timeline_t_s,
                                    self.figures.timeline_min_separation_m)
            self.scene.show_hotspots(self.figures.hotspots)
            hs = self.figures.hotspots
            text = (f"{len(hs)} hotspot(s) in the report; first: {hs[0].describe()}" if hs
                    else "The report lists no hotspots: every pair stays beyond the warning "
                         "distance.")
            self.panel.show_hotspots(text, len(hs))

    # --------------------------------------------------------------- the loop
    def _loop(self) -> None:
        last = time.monotonic()
        while not self._stop.is_set():
            start = time.monotonic()
            try:
                with self._lock:
                    self.tick(start - last)
            except Exception:  # a bad frame must not kill the viewer; say so and go on
                log.exception("viewer update failed")
            last = start
            elapsed = time.monotonic() - start
            # Always yield a little, even when a tick overruns, so viser's thread gets the GIL.
            self._stop.wait(max(self._period_s - elapsed, 0.002))

    def render_now(self) -> None:
        """Bring scene and panel up to date at once (without advancing the clock)."""
        with self._lock:
            self._last_panel = 0.0
            self.tick(0.0)

    def tick(self, wall_dt_s: float) -> None:
        """One update: frame, scene, camera, panel. Called by the loop (or a test) with the lock."""
        frame = self.source.current(wall_dt_s)
        if frame is None:
            return
        self._frame = frame
        key = (self._generation, frame.key)
        if key != self._rendered_key:
            self._rendered_key = key
            self.last_bytes = self._render(frame)
        self._move_camera(frame)
        now = time.monotonic()
        if now - self._last_panel >= self._panel_period_s:
            self._last_panel = now
            self._refresh_panel(frame)

    def _render(self, frame: SceneFrame) -> int:
        candidates = None
        if isinstance(self.source, RecordingSource) and self.figures is not None:
            candidates = self.figures.candidate_pairs
        lines = proximity_lines(frame.pos, frame.state, self.params, candidates)
        self._lines = lines
        trail = (self.source.history(TRAIL_FRAMES, TRAIL_STRIDE)
                 if self.scene.trails_enabled else None)
        return self.scene.show_frame(frame.pos, frame.led, frame.state, lines, trail, frame.t_s)

    # ------------------------------------------------------------------ panel
    def _refresh_panel(self, frame: SceneFrame) -> None:
        n = self.n_drones
        up = int(airborne(frame.state).sum())
        crashed = int((frame.state == DroneState.CRASHED).sum())
        warn = self.params.warning_distance_m
        if self.figures is not None and not self.source.live:
            sep = self.figures.min_separation_at(frame.t_s)
            sep_text = "—" if math.isinf(sep) else f"{sep:.2f} m"
        else:
            sep = None if self._lines is None else min_separation_m(self._lines)
            sep_text = f"≥ {warn:g} m" if sep is None else f"{sep:.2f} m"
        figs = self.figures
        rows = [
            ("time", f"{frame.t_s:.2f} s" + (
                f" of {self.source.clock.t1:.2f} s" if not self.source.live else " (live)")),
            ("drones", f"{n} ({up} in the air, {crashed} crashed)"),
            ("min separation now", sep_text),
            ("max P_coll", "—" if figs is None or figs.max_p_coll is None
             else f"{figs.max_p_coll:.3g}" + (
                 " (meets ε)" if figs.max_p_coll < self.params.epsilon else " (above ε)")),
            ("longest flight", "—" if figs is None or figs.makespan_m is None
             else f"{figs.makespan_m:.1f} m"),
        ]
        self.panel.show_figures(rows)
        if isinstance(self.source, RecordingSource):
            self.panel.show_time(frame.t_s, self.source.clock.playing)
            self.panel.mark_now(frame.t_s)
        self._refresh_selected(frame)

    def _refresh_selected(self, frame: SceneFrame) -> None:
        k = self.selected
        if k is None:
            self.scene.mark_selected(None)
            return
        self.panel.show_drone(k, self.describe_drone(k, frame))
        self.scene.mark_selected(frame.pos[k], f"drone {k}")

    def describe_drone(self, k: int, frame: SceneFrame) -> str:
        """The inspector text for drone ``k`` at ``frame``: id, state, position, speed, LED,
        link statistics."""
        p = frame.pos[k]
        speed = "—" if frame.vel is None else f"{float(np.linalg.norm(frame.vel[k])):.2f} m/s"
        r, g, b = (int(v) for v in frame.led[k])
        lines = [f"**drone {k}** — {DroneState(int(frame.state[k])).name.lower()}",
                 f"position ({p[0]:.2f}, {p[1]:.2f}, {p[2]:.2f}) m",
                 f"speed {speed}", f"LED ({r}, {g}, {b})"]
        link = self.source.recording.link if isinstance(self.source, RecordingSource) else {}
        if link:
            stats = ", ".join(f"{name} {_fmt(link[name][k])}" for name in LINK_STATS
                              if name in link)
            lines.append(f"link: {stats}")
        else:
            lines.append("link: no statistics (plans have no radio link; live runs report "
                         "them at the end)")
        return "  \n".join(lines)

    def _on_connect(self, client: viser.ClientHandle) -> None:
        with self._lock:
            self.first_client.set()
            if self._autoplay and isinstance(self.source, RecordingSource):
                self.source.clock.play()
                self._last_panel = 0.0
            self._autoplay = False

    # ---------------------------------------------------------------- actions
    def toggle_play(self) -> None:
        with self._lock:
            self._autoplay = False
            if isinstance(self.source, RecordingSource):
                self.source.clock.toggle()
                self._last_panel = 0.0

    def set_speed(self, factor: float) -> None:
        with self._lock:
            if isinstance(self.source, RecordingSource):
                self.source.clock.set_speed(factor)

    def seek(self, t_s: float) -> None:
        with self._lock:
            self._autoplay = False
            if isinstance(self.source, RecordingSource):
                self.source.clock.seek(t_s)

    def step_frames(self, n: int) -> None:
        with self._lock:
            self._autoplay = False
            if isinstance(self.source, RecordingSource):
                self.source.clock.step(n)
                self._last_panel = 0.0

    def camera_preset(self, name: str) -> None:
        with self._lock:
            mode = name.lower()
            if mode not in ("show", "overhead", "audience", "orbit", "free"):
                raise ValueError(f"unknown camera preset {name!r}")
            self.camera_mode = mode
            if mode == "show":
                self._aim_at_show()
            elif mode in ("overhead", "audience"):
                self.set_camera(getattr(cameras, mode)(self.scene.bounds))

    def follow_drone(self, drone: int) -> None:
        with self._lock:
            self._check_drone(drone)
            self.camera_mode, self.follow_id = "follow", drone

    def step_hotspot(self, direction: int) -> None:
        """Jump the timeline to the next (or previous) report hotspot and frame its pair."""
        with self._lock:
            if self.figures is None or not self.figures.hotspots or \
                    not isinstance(self.source, RecordingSource):
                return
            self._autoplay = False
            hs = self.figures.hotspots
            self.hotspot_index = (self.hotspot_index + direction) % len(hs)
            h = hs[self.hotspot_index]
            clock = self.source.clock
            clock.playing = False
            clock.seek(h.t_s)
            k = clock.frame
            pos = self.source.recording.pos[k]
            self.camera_mode = "free"
            self.set_camera(cameras.frame_pair(pos[h.pair[0]], pos[h.pair[1]]))
            self.scene.label_hotspot(self.hotspot_index + 1, h)
            self.panel.show_hotspots(
                f"hotspot {self.hotspot_index + 1} of {len(hs)}: {h.describe()}", len(hs))
            self.selected = h.pair[0]
            self._last_panel = 0.0

    def select_drone(self, drone: int | None) -> None:
        with self._lock:
            if drone is not None:
                self._check_drone(drone)
            self.selected = drone
            self._last_panel = 0.0

    def set_trails(self, enabled: bool) -> None:
        with self._lock:
            self.scene.set_trails(enabled)
            self._rendered_key = None

    def set_layer_visible(self, layer: str, visible: bool) -> None:
        with self._lock:
            nodes = {"halo": self.scene.halos, "targets": (self.scene.targets,),
                     "geofence": (self.scene.geofence,), "proximity": (self.scene.proximity,)}
            if layer == "proximity":
                self.scene.proximity_enabled = visible
            for node in nodes[layer]:
                if node is not None:
                    node.visible = visible
            self._rendered_key = None

    def _check_drone(self, drone: int) -> None:
        if not 0 <= drone < self.n_drones:
            raise ValueError(f"no drone {drone}: this show has drones 0 to {self.n_drones - 1}")

    def _on_click(self, event: viser.SceneClickEvent) -> None:
        with self._lock:
            if self._frame is None:
                return
            k = pick_drone(np.array(event.ray_origin), np.array(event.ray_direction),
                           self._frame.pos)
            if k is not None:
                self.selected = k
                self._last_panel = 0.0

    # ----------------------------------------------------------------- camera
    def _aim_at_show(self) -> None:
        """The default view of the show's current bounds, for browsers connected and to come."""
        self._aimed_bounds = self.scene.bounds
        pose = cameras.show_view(self.scene.bounds)
        set_initial_camera(self.server, pose)
        self.set_camera(pose)

    def set_camera(self, pose: CameraPose) -> None:
        """Move every connected browser's camera to ``pose``."""
        for client in self.server.get_clients().values():
            with client.atomic():
                client.camera.position = pose.position
                client.camera.look_at = pose.look_at

    def _move_camera(self, frame: SceneFrame) -> None:
        if self.camera_mode == "show":
            if self.scene.bounds is not self._aimed_bounds:  # a live show spreads out
                self._aim_at_show()
        elif self.camera_mode == "orbit":
            angle = 2.0 * math.pi * (time.monotonic() % ORBIT_PERIOD_S) / ORBIT_PERIOD_S
            self.set_camera(cameras.orbit(self.scene.bounds, angle))
        elif self.camera_mode == "follow":
            self.set_camera(cameras.follow(frame.pos[self.follow_id]))


def _fmt(v: object) -> str:
    f = float(v)  # type: ignore[arg-type]
    return f"{f:.3f}" if not f.is_integer() else f"{int(f)}"
