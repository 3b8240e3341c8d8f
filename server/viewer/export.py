"""Static playback: a recording rendered into plain files any browser replays, no Python needed.

``export_show(recording, out_dir)`` writes::

    OUT/index.html               opens the player on show.viser (serve OUT over HTTP)
    OUT/show.viser               viser's serialized scene: every frame, zstd-compressed
    OUT/viser-client/index.html  the viser client build copied from the installed wheel
    OUT/show.html                one self-contained file (scene embedded), for small shows

The scene is the same as the live viewer's (glowing drones, proximity lines, hotspot markers,
ghost targets, grid, geofence) without the Python panel; the client's own playback bar gives
play/pause, speed and scrubbing. Frames are downsampled to ``fps`` (default 10 per second);
positions stay float32 and colours are only written when they change.
"""

from __future__ import annotations

import base64
import shutil
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import viser

from planner.limits import ScoringParams
from planner.recording import Recording
from server.viewer import cameras
from server.viewer.figures import ShowFigures, score
from server.viewer.playback import show_bounds, start_server
from server.viewer.scene import ShowScene
from server.viewer.scene_state import proximity_lines
from server.viewer.session import geofence_of, set_initial_camera

DEFAULT_EXPORT_FPS = 10.0
#: Largest .viser (bytes) also written as the self-contained show.html (base64 adds a third).
MAX_EMBED_BYTES = 25_000_000
CLIENT_BUILD = Path(viser.__file__).parent / "client" / "build" / "index.html"
SCENE_FILE = "show.viser"
CLIENT_DIR = "viser-client"

_REDIRECT = """<!doctype html>
<meta charset="utf-8">
<title>Showlab show</title>
<meta http-equiv="refresh" content="0; url={client}/index.html?playbackPath=../{scene}&darkMode">
<p>Opening the show&hellip; <a href="{client}/index.html?playbackPath=../{scene}&darkMode">play</a>.
Serve this folder over HTTP (browsers refuse to fetch files from file:// pages).</p>
"""


@dataclass(frozen=True)
class ExportResult:
    """What :func:`export_show` wrote, with sizes in bytes."""

    index_html: Path
    scene_file: Path
    html_file: Path | None
    frames: int
    scene_bytes: int

    def bytes_per_drone_minute(self, n_drones: int, duration_s: float) -> float:
        return self.scene_bytes / (n_drones * max(duration_s, 1e-9) / 60.0)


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
                html: bool | None = None) -> ExportResult:
    """Render ``recording`` to static files in ``out_dir`` (see the module docstring).

    ``html``: write show.html too (None: only if the scene is under :data:`MAX_EMBED_BYTES`).
    """
    params = params or ScoringParams()
    figures = figures if figures is not None else score(recording, params)
    frames = export_frames(recording.t, fps)
    server = start_server("127.0.0.1", 0)
    try:
        scene_bytes = _serialize(server, recording, figures, params, frames)
    finally:
        server.stop()
    out = Path(out_dir)
    (out / CLIENT_DIR).mkdir(parents=True, exist_ok=True)
    shutil.copyfile(CLIENT_BUILD, out / CLIENT_DIR / "index.html")
    scene_path = out / SCENE_FILE
    scene_path.write_bytes(scene_bytes)
    index = out / "index.html"
    index.write_text(_REDIRECT.format(client=CLIENT_DIR, scene=SCENE_FILE), encoding="utf-8")
    html_path = None
    if html or (html is None and len(scene_bytes) <= MAX_EMBED_BYTES):
        html_path = out / "show.html"
        html_path.write_text(embed_html(scene_bytes), encoding="utf-8")
    return ExportResult(index, scene_path, html_path, int(frames.size), len(scene_bytes))


def _serialize(server: viser.ViserServer, recording: Recording, figures: ShowFigures,
               params: ScoringParams, frames: np.ndarray) -> bytes:
    bounds = show_bounds(recording)
    scene = ShowScene(server, recording.n_drones, bounds, geofence_of(recording.meta),
                      recording.targets)
    scene.show_hotspots(figures.hotspots)
    set_initial_camera(server, cameras.show_view(bounds))
    serializer = server.get_scene_serializer()
    previous_t = float(recording.t[frames[0]])
    for k in frames:
        t_k = float(recording.t[k])
        serializer.insert_sleep(t_k - previous_t)
        previous_t = t_k
        state = recording.state[k]
        lines = proximity_lines(recording.pos[k], state, params, figures.candidate_pairs)
        scene.show_frame(recording.pos[k], recording.led[k], state, lines)
    serializer.insert_sleep(1.0 / DEFAULT_EXPORT_FPS)  # hold the last frame a moment
    return serializer.serialize()
