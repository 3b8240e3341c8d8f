"""Formation checks on hand-made recordings: occupied only when lit and close, hold times."""

from __future__ import annotations

import numpy as np
import pytest

from planner.recording import DroneState, Recording
from server.grading import formation_check
from server.grading.formation_check import check_formation

POINTS = np.array([[0.0, 0.0, 5.0], [3.0, 0.0, 5.0]])


def recording(pos: np.ndarray, lit: np.ndarray, crashed_from: int | None = None) -> Recording:
    t_n, n = pos.shape[:2]
    state = np.full((t_n, n), DroneState.FLYING, dtype=np.uint8)
    if crashed_from is not None:
        state[crashed_from:, 0] = DroneState.CRASHED
    led = np.where(lit[..., None], 255, 0).astype(np.uint8) * np.ones((1, 1, 3), np.uint8)
    return Recording(t=np.arange(t_n) * 0.5, pos=pos, vel=np.zeros_like(pos), led=led,
                     state=state)


def flight() -> np.ndarray:
    """Samples 0-1 away, 2-5 on the points (swapped: drone 0 holds point 1), 6-7 away."""
    pos = np.tile([[10.0, 10.0, 0.0], [20.0, 10.0, 0.0]], (8, 1, 1))
    pos[2:6] = POINTS[::-1] + [0.2, 0.0, 0.0]
    return pos


def test_reached_held_and_visited_with_interchangeable_drones():
    r = check_formation(recording(flight(), np.ones((8, 2), bool)), POINTS, 0.5)
    assert r.reached and r.first_s == 1.0 and r.hold_s == 1.5 and r.visited == 1.0
    assert r.worst_gap_m == pytest.approx(0.2, abs=1e-6)


def test_a_dark_or_crashed_drone_occupies_nothing():
    dark = np.ones((8, 2), bool)
    dark[4, 1] = False  # drone 1 goes dark for one sample in the middle of the hold
    r = check_formation(recording(flight(), dark), POINTS, 0.5)
    assert r.reached and r.hold_s == 0.5  # samples 2-3 (0.5 s) and 5 alone
    crashed = check_formation(recording(flight(), np.ones((8, 2), bool), crashed_from=0),
                              POINTS, 0.5)
    assert not crashed.reached and crashed.first_s is None and crashed.visited == 0.5


def test_out_of_tolerance_is_not_reached_and_chunking_changes_nothing(monkeypatch):
    rec = recording(flight(), np.ones((8, 2), bool))
    assert not check_formation(rec, POINTS, 0.1).reached
    whole = check_formation(rec, POINTS, 0.5)
    monkeypatch.setattr(formation_check, "CHUNK_ELEMENTS", 4)  # one sample per chunk
    assert check_formation(rec, POINTS, 0.5) == whole


def test_never_lit_has_no_gap():
    r = check_formation(recording(flight(), np.zeros((8, 2), bool)), POINTS, 0.5)
    assert (r.reached, r.visited, r.hold_s, r.worst_gap_m) == (False, 0.0, 0.0, None)
