"""Time chunks: how the metric passes walk a recording in O(N * chunk) memory."""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from planner.recording import DroneState, Recording

#: Elements (samples x drones) processed per time chunk.
CHUNK_ELEMENTS = 2_000_000


def time_chunks(n_samples: int, n_drones: int, overlap: int) -> Iterator[tuple[int, int]]:
    """Sample ranges [k0, k1) covering 0..n_samples, each next one starting ``overlap``
    samples before the last one ended, so every span of ``overlap`` intervals (``overlap + 1``
    samples) lies wholly inside one range; about :data:`CHUNK_ELEMENTS` elements each."""
    step = max(overlap + 2, CHUNK_ELEMENTS // max(n_drones, 1))
    k0 = 0
    while True:
        k1 = min(n_samples, k0 + step)
        yield k0, k1
        if k1 >= n_samples:
            return
        k0 = k1 - overlap


@dataclass(frozen=True)
class FlightChunk:
    """Samples [k0, k1) of a recording, as the metric passes read them: ``vel`` (T', N, 3)
    m/s is zero where a drone has crashed (a falling wreck is not flying); ``own_end`` is
    where the next chunk begins (``k1`` for the last), so a pass that sums over intervals
    or stencils counts those starting before it and none twice."""

    k0: int
    k1: int
    own_end: int
    t: np.ndarray  # (T',) s
    pos: np.ndarray  # (T', N, 3) m, float32
    vel: np.ndarray  # (T', N, 3) m/s, float32
    state: np.ndarray  # (T', N) DroneState
    crashed: np.ndarray  # (T', N) bool

    @cached_property
    def grounded(self) -> np.ndarray:
        """(T', N) bool: landed or crashed (touching down stops a drone: contact, not
        flight)."""
        return self.crashed | (self.state == DroneState.LANDED)


def flight_chunks(recording: Recording, overlap: int) -> Iterator[FlightChunk]:
    """The recording in :func:`time_chunks` with ``overlap``, crashed velocities zeroed."""
    n_samples = recording.n_samples
    for k0, k1 in time_chunks(n_samples, recording.n_drones, overlap):
        vel, state = recording.vel[k0:k1], recording.state[k0:k1]
        crashed = state == DroneState.CRASHED
        if crashed.any():
            vel = np.where(crashed[..., None], np.float32(0), vel)
        yield FlightChunk(k0, k1, k1 if k1 >= n_samples else k1 - overlap, recording.t[k0:k1],
                          recording.pos[k0:k1], vel, state, crashed)
