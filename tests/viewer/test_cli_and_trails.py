"""``showlab view`` on the command line, and the trail geometry."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from planner.recording import Recording
from server.cli import main
from server.viewer.scene import box_edges, grid_cell_m, trail_segments
from tests.viewer.shows import ring_show


def test_view_export_writes_a_replay_and_reports_its_size(tmp_path: Path, capsys):
    rec = ring_show(n=5, samples=50, near_miss_m=0.5)
    path = rec.save(tmp_path / "rec.npz")
    assert main(["view", str(path), "--export", str(tmp_path / "site"), "--fps", "5"]) == 0
    out = capsys.readouterr().out
    assert "per drone-minute" in out and (tmp_path / "site" / "show.viser").is_file()
    assert f"open {tmp_path / 'site' / 'index.html'} in a browser" in out
    assert "viser" not in out.replace("show.viser", "")  # no banner of viser's own
    assert "╭" not in out and "Server stopped" not in out


def test_exporting_a_still_formation_states_no_rate_per_minute(tmp_path: Path, capsys):
    r = ring_show(n=3, samples=2)
    still = Recording(r.t[:1], r.pos[:1], r.vel[:1], r.led[:1], r.state[:1], meta=r.meta)
    path = still.save(tmp_path / "still.npz")
    assert main(["view", str(path), "--export", str(tmp_path / "site")]) == 0
    out = capsys.readouterr().out
    assert "(1 frames, " in out and "per drone-minute" not in out


def test_view_refuses_a_file_that_is_not_a_show(tmp_path: Path, capsys):
    bad = tmp_path / "notes.txt"
    bad.write_text("hello")
    assert main(["view", str(bad)]) == 2
    assert "is not a recording" in capsys.readouterr().err


def test_trails_join_consecutive_positions_and_fade_with_age():
    hist = np.arange(3 * 2 * 3, dtype=np.float32).reshape(3, 2, 3)  # K=3 samples, N=2 drones
    colors = np.array([[200, 100, 0], [0, 0, 200]], np.uint8)
    seg, col = trail_segments(hist, colors)
    assert seg.shape == (4, 2, 3) and col.shape == (4, 2, 3)
    np.testing.assert_array_equal(seg[0], hist[:2, 0])  # drone 0, oldest step
    np.testing.assert_array_equal(seg[3], hist[1:, 1])  # drone 1, newest step
    assert col[0, 0, 0] < col[2, 0, 0] < 200  # older is darker, never brighter than the LED


def test_box_has_twelve_axis_aligned_edges_and_grid_cells_are_round():
    edges = box_edges(np.zeros(3), np.array([1.0, 2.0, 3.0]))
    assert edges.shape == (12, 2, 3)
    lengths = sorted(np.linalg.norm(edges[:, 1] - edges[:, 0], axis=1).round(6).tolist())
    assert lengths == [1.0] * 4 + [2.0] * 4 + [3.0] * 4
    assert grid_cell_m(10.0) == 0.5 and grid_cell_m(200.0) == 10.0 and grid_cell_m(1e5) == 100.0
