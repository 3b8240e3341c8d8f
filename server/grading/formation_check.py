"""Whether a recorded show formed a given formation, lit, and for how long.

A formation point is *occupied* at a sample when a drone whose LED is on (any channel > 0)
and which is not crashed is within ``tolerance_m`` of it. Drones are interchangeable: any
drone may occupy any point. As long as the points are more than ``2 * tolerance_m`` apart
(the assignment loader checks it), one drone occupies at most one point, so "every point
occupied" means the formation is shown by distinct drones.

Cost O(T * N * M) distance evaluations, vectorized over samples, drones and points in chunks
of at most :data:`CHUNK_ELEMENTS` (fine for the course's shows of tens of drones).
"""

from __future__ import annotations

import numpy as np
from pydantic import BaseModel, Field

from planner.recording import DroneState, Recording

#: Upper bound on the sample x drone x point elements computed at once.
CHUNK_ELEMENTS = 4_000_000


class FormationResult(BaseModel):
    """How a show met one formation. Times in seconds of show time."""

    reached: bool = Field(description="at some sample every point was occupied")
    first_s: float | None = Field(description="first time every point was occupied")
    hold_s: float = Field(description="longest continuous time every point stayed occupied")
    visited: float = Field(description="share of the points occupied at some sample (0..1)")
    worst_gap_m: float | None = Field(
        description="at the best sample, the distance from the worst-served point to its "
                    "nearest lit drone, m (null: no drone was ever lit)")


def occupancy(recording: Recording, points: np.ndarray, tolerance_m: float
              ) -> tuple[np.ndarray, np.ndarray]:
    """``(occupied (T, M) bool, gap (T,) m)``: which points are occupied at each sample, and
    the largest nearest-lit-drone distance over the points at each sample (inf if none lit)."""
    pts = np.asarray(points, dtype=np.float64)
    t_total, n = recording.n_samples, recording.n_drones
    step = max(1, CHUNK_ELEMENTS // max(1, n * len(pts)))
    occupied = np.zeros((t_total, len(pts)), dtype=bool)
    gap = np.full(t_total, np.inf)
    for a in range(0, t_total, step):
        b = min(t_total, a + step)
        pos = recording.pos[a:b].astype(np.float64)                      # (t, N, 3)
        lit = (recording.led[a:b].max(axis=2) > 0) & (recording.state[a:b] != DroneState.CRASHED)
        d = np.linalg.norm(pos[:, :, None, :] - pts[None, None], axis=3)  # (t, N, M)
        d = np.where(lit[:, :, None], d, np.inf)
        nearest = d.min(axis=1)                                           # (t, M)
        occupied[a:b] = nearest <= tolerance_m
        gap[a:b] = nearest.max(axis=1)
    return occupied, gap


def check_formation(recording: Recording, points: np.ndarray, tolerance_m: float
                    ) -> FormationResult:
    """See the module docstring."""
    occupied, gap = occupancy(recording, points, tolerance_m)
    full = occupied.all(axis=1)
    t = recording.t
    first = int(np.argmax(full)) if full.any() else None
    return FormationResult(
        reached=first is not None, first_s=None if first is None else float(t[first]),
        hold_s=_longest_run_s(full, t), visited=float(occupied.any(axis=0).mean()),
        worst_gap_m=float(gap.min()) if np.isfinite(gap.min()) else None)


def _longest_run_s(mask: np.ndarray, t: np.ndarray) -> float:
    """Longest ``t[end] - t[start]`` over runs of consecutive True samples."""
    if not mask.any():
        return 0.0
    edges = np.diff(np.concatenate([[0], mask.astype(np.int8), [0]]))
    starts, ends = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1) - 1
    return float((t[ends] - t[starts]).max())
