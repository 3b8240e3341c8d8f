"""``showlab view`` tells recordings, plans and formations apart by content."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from planner.formations.base import Formation
from planner.io import save_formation
from planner.limits import DroneLimits
from planner.trajectories.plan import from_moves
from server.viewer.loading import load_show
from tests.viewer.shows import ring_show


def test_recording_npz_and_json_load_whatever_the_file_is_called(tmp_path: Path):
    rec = ring_show(n=3, samples=10)
    npz = rec.save(tmp_path / "show.npz")
    renamed = tmp_path / "show.json"
    npz.rename(renamed)  # content decides, not the extension
    np.testing.assert_array_equal(load_show(renamed).pos, rec.pos)
    as_json = tmp_path / "rec.json"
    as_json.write_text(json.dumps(rec.to_json_dict()))
    np.testing.assert_allclose(load_show(as_json).pos, rec.pos)


def test_plan_json_is_sampled_into_a_recording(tmp_path: Path):
    start = np.array([[0.0, 0.0, 0.0], [3.0, 0.0, 0.0]])
    moves = np.stack([start, start + [0, 0, 10.0], start + [5.0, 0, 10.0]], axis=1)
    plan = from_moves(moves, DroneLimits())
    path = plan.save(tmp_path / "plan.json")
    rec = load_show(path)
    assert rec.n_drones == 2 and rec.duration_s == pytest.approx(plan.duration_s)
    np.testing.assert_allclose(rec.pos[-1], moves[:, -1], atol=1e-4)


def test_formation_json_is_one_still_lit_frame(tmp_path: Path):
    f = Formation("square", np.array([[0.0, 0, 10], [2.0, 0, 10], [0, 2.0, 10], [2.0, 2, 10]]),
                  np.array([[255, 0, 0]] * 4, np.uint8))
    path = save_formation(f, tmp_path / "f.json")
    rec = load_show(path)
    assert rec.n_samples == 1 and rec.n_drones == 4
    assert rec.led[0, 0].tolist() == [255, 0, 0]
    untagged = tmp_path / "g.json"  # just points and colours is a formation too
    untagged.write_text(json.dumps({"points": f.points.tolist(), "colors": f.colors.tolist()}))
    np.testing.assert_array_equal(load_show(untagged).pos[0], f.points.astype(np.float32))


@pytest.mark.parametrize("content, message", [
    (b"\x00\x01not json", "not a recording"),
    (b'{"hello": 1}', "nor a formation"),
    (b"[1, 2]", "nor a formation"),
])
def test_other_files_get_a_clear_error(tmp_path: Path, content: bytes, message: str):
    path = tmp_path / "x.json"
    path.write_bytes(content)
    with pytest.raises(ValueError, match=message):
        load_show(path)
    with pytest.raises(ValueError, match="no such file"):
        load_show(tmp_path / "missing.npz")
