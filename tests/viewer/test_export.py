"""Static export: plain files holding every (downsampled) frame, replayable without Python."""

from __future__ import annotations

from pathlib import Path

import msgspec
import numpy as np
import pytest
import zstandard

from server.viewer.export import SCENE_FILE, export_frames, export_show
from server.viewer.figures import ShowFigures
from tests.viewer.shows import ring_show


def no_report() -> ShowFigures:
    return ShowFigures((), np.zeros(0), np.zeros(0), None, None, np.empty((0, 2), np.int64))


def read_viser(path: Path) -> dict:
    """Decode a .viser file: 8-byte size, zstd( 8-byte msgpack length, msgpack, buffers )."""
    raw = path.read_bytes()
    inner = zstandard.ZstdDecompressor().decompress(raw[8:], max_output_size=1 << 30)
    n = int.from_bytes(inner[:8], "little")
    return msgspec.msgpack.decode(inner[8:8 + n])


def test_export_frames_downsample_to_the_requested_rate():
    t = np.arange(100) / 25.0  # 0 .. 3.96 s
    k = export_frames(t, 10.0)
    assert k[0] == 0 and k[-1] == 99 and len(k) == 41
    assert np.all(np.diff(t[k][:-1]) == pytest.approx(0.1, abs=0.021))
    assert export_frames(t, 100.0).tolist() == list(range(100))  # never invents samples
    with pytest.raises(ValueError, match="fps"):
        export_frames(t, 0.0)


def test_export_writes_an_index_that_holds_the_scene_and_the_scene_file(tmp_path: Path):
    rec = ring_show(n=8, samples=100)
    result = export_show(rec, tmp_path / "out", fps=10.0, figures=no_report())
    out = tmp_path / "out"
    assert result.index_html == out / "index.html" and result.embedded
    index = result.index_html.read_text()
    assert "__VISER_EMBED_DATA__" in index and "http-equiv" not in index  # plays from disk
    assert (out / "viser-client" / "index.html").stat().st_size > 100_000
    assert sorted(p.name for p in out.iterdir()) == ["index.html", SCENE_FILE, "viser-client"]
    doc = read_viser(result.scene_file)
    assert doc["durationSeconds"] == pytest.approx(rec.duration_s + 0.1, abs=0.05)
    times = [t for t, m in doc["messages"]
             if m.get("type") == "SceneNodeUpdateMessage" and m.get("name") == "/drones/core"
             and "points" in m.get("updates", {})]
    assert len(times) == result.frames == 41
    assert times == sorted(times)
    per_dm = result.bytes_per_drone_minute(rec.n_drones, rec.duration_s)
    assert per_dm < 30_000  # 10 fps float32 positions, compressed


def test_a_scene_too_large_to_embed_gets_an_entry_page_that_works_served_and_from_disk(
        tmp_path: Path):
    result = export_show(ring_show(n=4, samples=25), tmp_path / "big show", figures=no_report(),
                         embed=False)
    assert not result.embedded
    page = result.index_html.read_text()
    assert "__VISER_EMBED_DATA__" not in page and "http-equiv" not in page
    # Served: a script sends the browser to the client on show.viser; from disk: the command.
    assert f'location.replace("viser-client/index.html?playbackPath=../{SCENE_FILE}' in page
    assert 'location.protocol !== "file:"' in page
    assert f"python3 -m http.server --directory '{(tmp_path / 'big show').resolve()}'" in page


def test_the_export_draws_the_obstacles_and_moves_the_moving_ones_frame_by_frame(
        tmp_path: Path):
    from tests.viewer.test_obstacles import obstacle_show

    rec = obstacle_show()  # a fixed tower and a balloon crossing 12 m in 3.96 s
    result = export_show(rec, tmp_path / "out", fps=10.0)
    messages = read_viser(result.scene_file)["messages"]
    meshes = [m["name"] for _, m in messages if m["type"] == "MeshMessage"]
    assert meshes == ["/obstacles/0", "/obstacles/1"]
    assert any(m["type"] == "LineSegmentsMessage" and m["name"] == "/obstacles/clearance"
               for _, m in messages)
    moves = [(t, m["position"]) for t, m in messages
             if m["type"] == "SetPositionMessage" and m["name"].startswith("/obstacles/")]
    assert {m["name"] for _, m in messages if m["type"] == "SetPositionMessage"
            and m["name"].startswith("/obstacles/")} == {"/obstacles/1"}  # the tower stays
    assert len(moves) == result.frames
    t_mid, at_mid = moves[len(moves) // 2]
    assert at_mid[0] == pytest.approx(-6.0 + 12.0 * t_mid / 3.96, abs=0.35)
