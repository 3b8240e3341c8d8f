"""Where the frames come from: a recording played back on a clock, or a running simulation.

Both give the viewer session a :class:`SceneFrame` per tick; the session does not care which.
"""

from __future__ import annotations

import threading
from dataclasses import dataclass
from typing import Any

import numpy as np

from planner.recording import Recording
from server.viewer.scene_state import frame_index

#: Lowest and highest playback speed factor.
MIN_SPEED, MAX_SPEED = 0.25, 8.0


@dataclass(frozen=True)
class SceneFrame:
    """One instant of the show. ``key`` changes whenever the content does."""

    key: int
    t_s: float
    pos: np.ndarray  # (N, 3) float32 m
    led: np.ndarray  # (N, 3) uint8
    state: np.ndarray  # (N,) uint8 DroneState
    vel: np.ndarray | None  # (N, 3) float32 m/s, None if unknown


class PlaybackClock:
    """Playback time over ``[t0, t1]`` seconds: play/pause, speed, seek, frame steps.

    Invariants: ``t0 <= t_s <= t1``; it starts paused at ``t0`` (nothing plays before someone
    looks: the viewer session calls :meth:`play` when the first browser connects); reaching the
    end pauses; ``speed`` in [0.25, 8].
    """

    def __init__(self, t: np.ndarray) -> None:
        self._t = np.asarray(t, dtype=np.float64)
        self.t0, self.t1 = float(self._t[0]), float(self._t[-1])
        self.t_s = self.t0
        self.playing = False
        self.speed = 1.0

    @property
    def frame(self) -> int:
        return frame_index(self._t, self.t_s)

    def advance(self, wall_dt_s: float) -> None:
        """Move on by ``wall_dt_s`` seconds of wall time at the current speed (if playing)."""
        if not self.playing:
            return
        self.t_s = min(self.t_s + wall_dt_s * self.speed, self.t1)
        if self.t_s >= self.t1:
            self.playing = False

    def play(self) -> None:
        """Play from here (from the start again when at the end); a single sample never plays."""
        if self.t_s >= self.t1:
            self.t_s = self.t0
        self.playing = self._t.size > 1

    def toggle(self) -> None:
        if self.playing:
            self.playing = False
        else:
            self.play()

    def set_speed(self, factor: float) -> None:
        if not MIN_SPEED <= factor <= MAX_SPEED:
            raise ValueError(f"playback speed must be in [{MIN_SPEED}, {MAX_SPEED}], got {factor}")
        self.speed = float(factor)

    def seek(self, t_s: float) -> None:
        self.t_s = min(max(float(t_s), self.t0), self.t1)

    def step(self, frames: int) -> None:
        """Pause and move ``frames`` samples forward (negative: back)."""
        self.playing = False
        k = min(max(self.frame + frames, 0), self._t.size - 1)
        self.t_s = float(self._t[k])


class RecordingSource:
    """Frames of a recording at the clock's time (the sample at or before it)."""

    live = False

    def __init__(self, recording: Recording) -> None:
        self.recording = recording
        self.clock = PlaybackClock(recording.t)

    def current(self, wall_dt_s: float) -> SceneFrame:
        self.clock.advance(wall_dt_s)
        k = self.clock.frame
        r = self.recording
        return SceneFrame(k, self.clock.t_s, r.pos[k], r.led[k], r.state[k], r.vel[k])

    def history(self, frames: int, stride: int) -> np.ndarray:
        """Positions (K,N,3) of up to ``frames`` samples ending now, every ``stride``-th."""
        k = self.clock.frame
        start = max(0, k - (frames - 1) * stride)
        return self.recording.pos[start:k + 1][::-1][::stride][::-1]


class LiveSource:
    """The latest frame a running engine handed to :meth:`push` (a copy: the engine may reuse
    its buffers). Pushing is O(N) and never waits for the viewer."""

    live = True

    def __init__(self, n_drones: int, history_frames: int = 25) -> None:
        self.n_drones = n_drones
        self._lock = threading.Lock()
        self._latest: SceneFrame | None = None
        self._previous_pos: np.ndarray | None = None
        self._previous_t: float | None = None
        self._history = np.zeros((history_frames, n_drones, 3), dtype=np.float32)
        self._history_len = 0
        self._count = 0

    def push(self, frame: Any) -> None:
        """Store one engine frame (``t_s``, ``pos`` (N,3), ``led`` (N,3), ``state`` (N,))."""
        pos = np.array(frame.pos, dtype=np.float32)
        if pos.shape != (self.n_drones, 3):
            raise ValueError(f"live frame has positions {pos.shape}, "
                             f"the viewer was opened for {self.n_drones} drones")
        t_s = float(frame.t_s)
        vel = None
        if self._previous_pos is not None and self._previous_t is not None and \
                t_s > self._previous_t:
            vel = (pos - self._previous_pos) / np.float32(t_s - self._previous_t)
        self._previous_pos, self._previous_t = pos, t_s
        with self._lock:
            self._count += 1
            self._latest = SceneFrame(self._count, t_s, pos, np.array(frame.led, np.uint8),
                                      np.array(frame.state, np.uint8), vel)
            self._history[self._count % self._history.shape[0]] = pos  # ring buffer
            self._history_len = min(self._history_len + 1, self._history.shape[0])

    def current(self, wall_dt_s: float) -> SceneFrame | None:
        with self._lock:
            return self._latest

    def history(self, frames: int, stride: int) -> np.ndarray:
        with self._lock:
            size = self._history.shape[0]
            order = (self._count - np.arange(self._history_len)) % size  # newest first
            return self._history[order[::stride][:frames][::-1]]
