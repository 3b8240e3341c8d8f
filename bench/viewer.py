"""Benchmark of the viewer's per-frame update (Python side), printing JSON lines.

For 1000 and 5000 drones flying a moving formation with LEDs changing every frame:

* ``update``: what the viewer does per frame -- proximity lines from precomputed candidate
  pairs, display colours, and in-place float32 updates of the batched nodes;
* ``naive``: the baseline, measured in the same run -- re-creating the point-cloud and line nodes
  every frame from float64 arrays (what a first attempt usually does);
* ``live_push``: the cost of ``LiveView.on_frame`` on the simulation thread (copy, no waiting);
* ``live_tick``: a live update, which also finds close pairs with a KD-tree (measured with the
  panel refreshed every frame; the viewer refreshes it at 5 Hz);
* ``export``: compressed bytes per drone-minute of a static export at 10 fps.

Times are medians in milliseconds; ``bytes_per_frame`` counts the arrays queued for the wire.
Run: ``.venv/bin/python bench/viewer.py`` (``--quick`` for a short run).
"""

from __future__ import annotations

import argparse
import json
import statistics
import tempfile
import time
from types import SimpleNamespace

import numpy as np

from planner.limits import Geofence, ScoringParams
from planner.recording import DroneState, Recording
from server.viewer.cameras import ShowBounds
from server.viewer.export import export_show
from server.viewer.figures import ShowFigures
from server.viewer.live import LiveView
from server.viewer.scene import ShowScene
from server.viewer.scene_state import pairs_within, proximity_lines
from server.viewer.servers import start_server, stop_server
from server.viewer.sources import LiveSource

PARAMS = ScoringParams()


def moving_show(n: int, frames: int, rate_hz: float = 25.0) -> Recording:
    """A grid of ``n`` drones 2.5 m apart drifting and bobbing, LEDs cycling every frame."""
    side = int(np.ceil(np.sqrt(n)))
    ij = np.stack(np.unravel_index(np.arange(n), (side, side)), axis=1) * 2.5
    t = np.arange(frames) / rate_hz
    pos = np.empty((frames, n, 3), np.float32)
    pos[:, :, :2] = ij[None] + 0.5 * t[:, None, None]
    pos[:, :, 2] = 30.0 + np.sin(t[:, None] + ij[None, :, 0] * 0.1)
    pos[:, 1, :2] = pos[:, 0, :2] + 1.2  # one pair inside the warning distance
    led = ((np.arange(frames)[:, None, None] * 7 + np.arange(n)[None, :, None]
            + np.array([0, 85, 170])) % 256).astype(np.uint8)
    state = np.full((frames, n), DroneState.FLYING, np.uint8)
    return Recording(t, pos, np.zeros_like(pos), led, state, meta={"sample_rate_hz": rate_hz})


def median_ms(samples: list[float]) -> float:
    return 1000.0 * statistics.median(samples)


def bench_update(rec: Recording, candidates: np.ndarray) -> dict:
    server = start_server("127.0.0.1", 0)
    try:
        scene = ShowScene(server, rec.n_drones, ShowBounds.of(rec.pos[0]), Geofence())
        times, sent = [], []
        for k in range(rec.n_samples):
            start = time.perf_counter()
            lines = proximity_lines(rec.pos[k], rec.state[k], PARAMS, candidates)
            sent.append(scene.show_frame(rec.pos[k], rec.led[k], rec.state[k], lines))
            times.append(time.perf_counter() - start)
            time.sleep(0.002)  # paced like the viewer loop, so viser's thread gets the GIL
        return {"ms_per_frame": median_ms(times), "bytes_per_frame": int(np.median(sent))}
    finally:
        stop_server(server)


def bench_naive(rec: Recording) -> dict:
    server = start_server("127.0.0.1", 0)
    try:
        times, sent = [], []
        for k in range(rec.n_samples):
            start = time.perf_counter()
            pos = rec.pos[k].astype(np.float64)
            colors = rec.led[k].astype(np.float64) / 255.0
            pairs = pairs_within(pos, PARAMS.warning_distance_m)
            seg = pos[pairs] if pairs.size else np.zeros((1, 2, 3))
            for k_glow, (scale, strength) in enumerate(((2.5, 0.18), (1.6, 0.5))):
                server.scene.add_point_cloud(f"/naive/glow{k_glow}", pos, colors * strength,
                                             point_size=0.3 * scale, precision="float32")
            server.scene.add_point_cloud("/naive/core", pos, colors, point_size=0.3,
                                         precision="float32")
            server.scene.add_line_segments("/naive/lines", seg, np.array([255, 48, 24]))
            times.append(time.perf_counter() - start)
            sent.append(3 * (pos.shape[0] * 12 + pos.shape[0] * 3) + seg.size * 4 + 3)
            time.sleep(0.002)
        return {"ms_per_frame": median_ms(times), "bytes_per_frame": int(np.median(sent))}
    finally:
        stop_server(server)


def bench_live(rec: Recording) -> dict:
    live = LiveView(rec.n_drones, port=0, update_hz=0.5)  # the bench drives the updates
    try:
        pushes, ticks = [], []
        source: LiveSource = live.session.source  # type: ignore[assignment]
        for k in range(rec.n_samples):
            frame = SimpleNamespace(t_s=rec.t[k], pos=rec.pos[k], led=rec.led[k],
                                    state=rec.state[k])
            start = time.perf_counter()
            live.on_frame(frame)
            pushes.append(time.perf_counter() - start)
            start = time.perf_counter()
            live.session.render_now()
            ticks.append(time.perf_counter() - start)
            time.sleep(0.002)
        assert source.current(0.0).key == rec.n_samples
        return {"push_ms": median_ms(pushes), "tick_ms": median_ms(ticks)}
    finally:
        stop_server(live.server)


def bench_export(rec: Recording) -> dict:
    figures = ShowFigures((), np.zeros(0), np.zeros(0), None, None, np.empty((0, 2), np.int64))
    with tempfile.TemporaryDirectory() as out:
        result = export_show(rec, out, fps=10.0, figures=figures, embed=False)
    return {"export_bytes_per_drone_minute": round(
        result.bytes_per_drone_minute(rec.n_drones, rec.duration_s)), "export_frames":
        result.frames}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer frames")
    args = parser.parse_args()
    frames = 25 if args.quick else 75
    for n in (1000, 5000):
        rec = moving_show(n, frames)
        candidates = np.array([[0, 1]], np.int64)
        ours, naive = bench_update(rec, candidates), bench_naive(rec)
        row = {"bench": "viewer_update", "drones": n, "frames": frames,
               "ms_per_frame": round(ours["ms_per_frame"], 3),
               "bytes_per_frame": ours["bytes_per_frame"],
               "naive_ms_per_frame": round(naive["ms_per_frame"], 3),
               "naive_bytes_per_frame": naive["bytes_per_frame"],
               "speedup_vs_naive": round(naive["ms_per_frame"] / ours["ms_per_frame"], 2),
               "goal_ms_at_5000": 2.0}
        live = bench_live(rec)
        row.update({"live_push_ms": round(live["push_ms"], 3),
                    "live_tick_ms": round(live["tick_ms"], 3)})
        if n == 1000:
            row.update(bench_export(moving_show(n, 250)))
        print(json.dumps(row), flush=True)


if __name__ == "__main__":
    main()
