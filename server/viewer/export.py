"""Static playback: a recording rendered into plain files any browser replays, no Python needed.

``export_show(recording, out_dir)`` writes::

    OUT/index.html               open this: the player, from disk or from any web server
    OUT/show.viser               viser's serialized scene: every frame, zstd-compressed
    OUT/viser-client/index.html  the viser client build copied from the installed wheel

:func:`write_scene` writes only ``show.viser`` (the course server keeps one per graded run and
serves the client once). For a scene up to :data:`MAX_EMBED_BYTES` (most shows),
``index.html`` is the client with the scene embedded: one file that plays wherever it is
opened. Above that, ``index.html`` opens the client on ``show.viser`` when served over HTTP;
opened from disk (where browsers refuse to let a page read another file) it says so and gives
the command that serves the folder.

The scene is the same as the live viewer's (glowing drones, proximity lines, hotspot markers,
ghost targets, grid, geofence, the show's obstacles with the report's clearance hotspots,
moving obstacles moving) without the Python panel; the client's own playback bar gives
play/pause, speed and scrubbing. Frames are downsampled to ``fps`` (default 10 per second);
positions stay float32 and colours are only written when they change.
"""

from __future__ import annotations

import base64
import shlex
import shutil
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import viser

from planner.atomic import write_atomic
from planner.limits import ScoringParams
from planner.obstacles import obstacles_from_json
from planner.recording import Recording
from planner.report import Report
from server.viewer import cameras
from server.viewer.figures import ShowFigures, figures_from_report, score
from server.viewer.playback import show_bounds
from server.viewer.scene import ShowScene
from server.viewer.scene_state import proximity_lines
from server.viewer.servers import start_server, stop_server
from server.viewer.session import geofence_of, set_initial_camera

DEFAULT_EXPORT_FPS = 10.0
#: Largest .viser (bytes) embedded in index.html (base64 adds a third to it).
MAX_EMBED_BYTES = 25_000_000
CLIENT_BUILD = Path(viser.__file__).parent / "client" / "build" / "index.html"
SCENE_FILE = "show.viser"
CLIENT_DIR = "viser-client"

#: The entry page of a scene too large to embed: to the player when served, else how to serve.
_ENTRY = """<!doctype html>
<html lang="en"><head><meta charset="utf-8"><title>Showlab show</title>
<script>
  if (location.protocol !== "file:") {{
    location.replace("{client}/index.html?playbackPath=../{scene}&darkMode");
  }}
</script>
<style>
  body {{ background: #080a16; color: #dde3f0; font: 16px/1.5 system-ui, sans-serif;
          max-width: 44em; margin: 3em auto; padding: 0 1em; }}
  code {{ background: #1c2036; padding: 0.15em 0.4em; border-radius: 4px; }}
</style></head>
<body>
<h1>Showlab show</h1>
<p>This show ({megabytes:.0f} MB of frames) is too large to be built into this page, and a
browser does not let a page opened from disk read the file beside it.
Serve this folder and open it through the server:</p>
<p><code>python3 -m http.server --directory {folder} 8000</code></p>
<p>then open <a href="http://localhost:8000/">http://localhost:8000/</a>.</p>
</body></html>
"""


@dataclass(frozen=True)
class ExportResult:
    """What :func:`export_show` wrote, with sizes in bytes."""

    index_html: Path  # the page to open
    scene_file: Path
    embedded: bool  # index.html holds the scene: it plays from disk too
    frames: int
    scene_bytes: int

    def bytes_per_drone_minute(self, n_drones: int, duration_s: float) -> float | None:
        """Scene bytes per drone per minute of show; None for a still (zero-length) show."""
        if duration_s <= 0.0:
            return None
        return self.scene_bytes / (n_drones * duration_s / 60.0)


def export_frames(t: np.ndarray, fps: float) -> np.ndarray:
    """Sample indices to export: the sample at or before each multiple of 1/fps from t[0], and
    the last sample (so the replay ends where the show does)."""
    if fps <= 0:
        raise ValueError(f"export fps must be positive, got {fps}")
    times = np.arange(t[0], t[-1] + 1e-9, 1.0 / fps)
    k = np.clip(np.searchsorted(t, times, side="right") - 1, 0, t.size - 1)
    return np.unique(np.append(k, t.size - 1).astype(np.int64))


def embed_html(scene_bytes: bytes) -> str:
    """The client build with the scene embedded (as ``StateSerializer.as_html`` builds it)."""
    client_html = CLIENT_BUILD.read_text(encoding="utf-8")
    inject = ('<script>window.__VISER_EMBED_DATA__="'
              + base64.b64encode(scene_bytes).decode("ascii")
              + '";window.__VISER_EMBED_CONFIG__={darkMode:true};</script>')
    head_end = client_html.index("</head>")
    return client_html[:head_end] + inject + client_html[head_end:]


def export_show(recording: Recording, out_dir: str | Path, *, fps: float = DEFAULT_EXPORT_FPS,
                params: ScoringParams | None = None, figures: ShowFigures | None = None,
                embed: bool | None = None,
                decorate: Callable[[ShowScene], None] | None = None) -> ExportResult:
    """Render ``recording`` to static files in ``out_dir`` (see the module docstring).

    ``embed``: build the scene into index.html (None: if it is at most
    :data:`MAX_EMBED_BYTES`). ``decorate(scene)`` adds a caller's own nodes and timed layers
    (:meth:`ShowScene.add_layer`) before the frames are written (the learning lab's view).
    """
    params = params or ScoringParams()
    figures = figures if figures is not None else score(recording, params)
    frames = export_frames(recording.t, fps)
    scene_bytes = serialize_scene(recording, figures, params, frames, decorate)
    out = Path(out_dir)
    (out / CLIENT_DIR).mkdir(parents=True, exist_ok=True)
    shutil.copyfile(CLIENT_BUILD, out / CLIENT_DIR / "index.html")
    scene_path = out / SCENE_FILE
    scene_path.write_bytes(scene_bytes)
    index = out / "index.html"
    embedded = embed if embed is not None else len(scene_bytes) <= MAX_EMBED_BYTES
    index.write_text(embed_html(scene_bytes) if embedded else _ENTRY.format(
        client=CLIENT_DIR, scene=SCENE_FILE, megabytes=len(scene_bytes) / 1e6,
        folder=shlex.quote(str(out.resolve()))), encoding="utf-8")
    return ExportResult(index, scene_path, embedded, int(frames.size), len(scene_bytes))


def write_scene(recording: Recording, report: Report, path: str | Path, *,
                fps: float = DEFAULT_EXPORT_FPS) -> Path:
    """Write only the scene file (what :func:`export_show` puts in ``show.viser``) of a
    recording already scored in ``report``, atomically: the course server keeps one per run and
    serves the viser client once for all of them. Its scoring parameters are the report's."""
    params = ScoringParams(**{k: getattr(report.params, k) for k in ScoringParams.model_fields})
    figures = figures_from_report(recording, report, params)
    data = serialize_scene(recording, figures, params, export_frames(recording.t, fps))
    return write_atomic(Path(path), lambda tmp: tmp.write_bytes(data))


def serialize_scene(recording: Recording, figures: ShowFigures, params: ScoringParams,
                    frames: np.ndarray,
                    decorate: Callable[[ShowScene], None] | None = None) -> bytes:
    """The ``.viser`` bytes of ``recording`` sampled at ``frames``, from a private viser
    server on a free loopback port that lives only while serializing."""
    server = start_server("127.0.0.1", 0)
    try:
        return _serialize(server, recording, figures, params, frames, decorate)
    finally:
        stop_server(server)


def _serialize(server: viser.ViserServer, recording: Recording, figures: ShowFigures,
               params: ScoringParams, frames: np.ndarray,
               decorate: Callable[[ShowScene], None] | None) -> bytes:
    bounds = show_bounds(recording)
    scene = ShowScene(server, recording.n_drones, bounds, geofence_of(recording.meta),
                      recording.targets)
    scene.show_hotspots(figures.hotspots)
    scene.set_obstacles(obstacles_from_json(recording.meta.get("obstacles")),
                        figures.obstacle_hotspots)
    if decorate is not None:
        decorate(scene)
    set_initial_camera(server, cameras.show_view(bounds))
    serializer = server.get_scene_serializer()
    previous_t = float(recording.t[frames[0]])
    for k in frames:
        t_k = float(recording.t[k])
        serializer.insert_sleep(t_k - previous_t)
        previous_t = t_k
        state = recording.state[k]
        lines = proximity_lines(recording.pos[k], state, params, figures.candidate_pairs)
        scene.show_frame(recording.pos[k], recording.led[k], state, lines, t_s=t_k)
    serializer.insert_sleep(1.0 / DEFAULT_EXPORT_FPS)  # hold the last frame a moment
    return serializer.serialize()
