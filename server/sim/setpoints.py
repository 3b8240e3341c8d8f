"""Each drone's current setpoint segment: a straight line flown with a trapezoidal profile.

A command (takeoff, goto, land) becomes one segment from where the drone's setpoint is to its
goal, timed by :mod:`planner.profiles` so that speed and acceleration stay within
:class:`~planner.limits.DroneLimits`. The path speed is capped per axis (horizontal, up, down);
the path acceleration is ``max_accel_mps2``. Everything is stored as arrays of shape (N, ...).

Invariants: between ``t0`` and ``t0 + duration`` the setpoint moves from ``start`` to ``goal``
along the straight line; before ``t0`` it rests at ``start``, after the end at ``goal``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from planner.limits import DroneLimits
from planner.profiles import Trapezoid
from server.sim.kernels.segments import (
    BAD_ID,
    NOT_FINITE,
    begin_segments,
    resample_drones,
    sample_segments,
)

#: How many sets of reused buffers :meth:`SetpointTracks.sample` remembers at once.
REUSED_BUFFER_SETS = 2


@dataclass
class _Filled:
    """What :meth:`SetpointTracks.sample` last wrote into one set of buffers ``out``: at
    ``t_s``, with every drone flagged in ``settled`` (N,) holding its ended segment's final
    values; ``begun`` holds the ids (arrays) of the drones that have begun a segment since,
    ``begun_count`` how many (more than N: rewrite every drone)."""

    out: tuple[np.ndarray, ...]
    settled: np.ndarray
    t_s: float = -np.inf
    begun: list[np.ndarray] = field(default_factory=list)
    begun_count: int = 0


class SetpointTracks:
    """The current segment of each of ``n`` drones; all drones start holding at the origin."""

    def __init__(self, n: int, limits: DroneLimits | None = None) -> None:
        if n < 0:
            raise ValueError(f"number of drones must be >= 0, got {n}")
        self.n = n
        self.limits = limits or DroneLimits()
        # Structure of arrays (3, N): the fleets read the samples row by row.
        self._start = np.zeros((3, n))
        self._goal = np.zeros((3, n))
        self._direction = np.zeros((3, n))
        self.t0_s = np.zeros(n)
        self._never_settled = np.zeros(n, dtype=bool)
        # what :meth:`sample` last wrote into each set of reused buffers, newest last
        self._filled: list[_Filled] = []
        accel = np.full(n, self.limits.max_accel_mps2)
        self._profile = Trapezoid.of(np.zeros(n), np.ones(n), accel)

    @property
    def start(self) -> np.ndarray:
        """(N,3) where each current segment starts, m (a view)."""
        return self._start.T

    @property
    def goal(self) -> np.ndarray:
        """(N,3) where each current segment ends, m (a view)."""
        return self._goal.T

    @property
    def segments(self) -> tuple[np.ndarray, ...]:
        """The segments as the kernels take them (views): ``t0_s``, the profile's
        ``length_m, accel_mps2, peak_speed_mps, ramp_s, duration_s`` (N,), ``start`` and
        ``direction`` (3, N)."""
        return (self.t0_s, *self._profile, self._start, self._direction)

    def settled(self, out: tuple[np.ndarray, np.ndarray, np.ndarray]) -> np.ndarray:
        """(N,) bool, read-only view: drones whose segment had ended when :meth:`sample` last
        wrote into the buffers ``out`` (their setpoint there is the segment's end point, at
        rest, until a new segment begins); none for buffers it does not remember."""
        known = [filled.settled for filled in self._filled if filled.out is out]
        view = (known or [self._never_settled])[0].view()
        view.flags.writeable = False
        return view

    @property
    def duration_s(self) -> np.ndarray:
        """(N,) seconds each current segment lasts (0 for a hold)."""
        return self._profile.duration_s

    def begin(self, ids: np.ndarray, start: np.ndarray, goal: np.ndarray,
              speed_mps: np.ndarray | float, t0_s: float) -> np.ndarray:
        """Start a segment for drones ``ids`` from ``start`` (k,3) to ``goal`` (k,3) at ``t0_s``.

        ``speed_mps`` (scalar or (k,)) is the asked path speed; it is capped so each axis
        respects the limits (the ground station refuses faster gotos before they get here).
        Returns the duration in seconds (k,).
        """
        ids = np.asarray(ids, dtype=np.intp).reshape(-1)
        start = np.asarray(start, dtype=np.float64).reshape(-1, 3)
        goal = np.asarray(goal, dtype=np.float64).reshape(-1, 3)
        if start.shape[0] != ids.size or goal.shape[0] != ids.size:
            raise ValueError(f"begin: {ids.size} ids need {ids.size} starts and goals, "
                             f"got {start.shape[0]} and {goal.shape[0]}")
        speed = np.broadcast_to(np.asarray(speed_mps, dtype=np.float64), ids.shape)
        if not ((speed > 0) & (speed < np.inf)).all():
            raise ValueError("begin: speed must be finite and > 0 m/s")
        lim, p = self.limits, self._profile
        duration = np.empty(ids.size)
        outcome = begin_segments(ids, start, goal, np.ascontiguousarray(speed), t0_s,
                                 lim.max_speed_horizontal_mps, lim.max_speed_up_mps,
                                 lim.max_speed_down_mps, lim.max_accel_mps2, self._start,
                                 self._goal, self._direction, self.t0_s, *p, duration)
        if outcome == BAD_ID:
            raise ValueError(f"begin: drone ids must be in 0..{self.n - 1}, got {ids.tolist()}")
        if outcome == NOT_FINITE:
            raise ValueError("begin: start and goal must be finite coordinates in metres")
        begun = ids.copy()  # the caller may reuse its array
        for filled in self._filled:
            filled.settled[ids] = False
            if filled.begun_count <= self.n:  # past N the next sample rewrites every drone
                filled.begun.append(begun)
            filled.begun_count += ids.size
        return duration

    def hold(self, ids: np.ndarray, position: np.ndarray, t0_s: float) -> None:
        """Hold drones ``ids`` still at ``position`` (k,3) from ``t0_s`` (a zero-length segment)."""
        position = np.asarray(position, dtype=np.float64).reshape(-1, 3)
        self.begin(ids, position, position, 1.0, t0_s)

    def brake(self, ids: np.ndarray, t_s: float) -> np.ndarray:
        """Bring drones ``ids`` to rest from their setpoint's state at ``t_s``: straight on along
        their current direction, slowing at the path acceleration ``max_accel_mps2``. Position
        and velocity stay continuous and no limit is exceeded (the speed only falls). Returns
        (k,) the time each comes to rest, s (``t_s`` for one already at rest).

        The braking is the second half of a triangular trapezoid segment whose peak speed is the
        drone's speed now: it began ``v / a`` before ``t_s``, ``v^2 / 2a`` behind the drone.
        """
        ids = np.asarray(ids, dtype=np.intp).reshape(-1)
        pos, vel, _ = self.sample(t_s)
        return self.brake_from(ids, pos[ids], vel[ids], t_s)

    def brake_from(self, ids: np.ndarray, pos: np.ndarray, vel: np.ndarray,
                   t_s: float) -> np.ndarray:
        """Bring drones ``ids`` to rest as :meth:`brake` does, from the setpoint state ``pos``
        (k,3) m and ``vel`` (k,3) m/s at ``t_s`` (a state the tracks do not hold, e.g. a
        velocity-mode reference). Returns (k,) the time each comes to rest, s."""
        speed = np.linalg.norm(vel, axis=1)
        moving = speed > 0.0
        accel = self.limits.max_accel_mps2
        stop_s = np.full(ids.size, t_s)
        self.hold(ids[~moving], pos[~moving], t_s)
        if moving.any():
            v = speed[moving]
            half = (v * v / (2.0 * accel))[:, None] * (vel[moving] / v[:, None])
            here = pos[moving]
            self.begin(ids[moving], here - half, here + half, v, t_s)
            ramp_s = v / accel
            self.t0_s[ids[moving]] -= ramp_s
            stop_s[moving] = t_s + ramp_s
        return stop_s

    def sample(self, t_s: float, out: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None
               ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Setpoint position (m), velocity (m/s) and acceleration (m/s^2) at ``t_s``, each (N,3).

        The arrays are transposed views of (3, N) arrays (``.T`` of each is contiguous): fresh
        ones, or the three (3, N) C-contiguous arrays ``out`` (a caller stepping every few
        milliseconds reuses its buffers; up to :data:`REUSED_BUFFER_SETS` sets are remembered,
        so a caller may alternate two). When the same ``out`` comes back at a later time, the
        drones whose segment had ended at the last call are not written again (a show holding
        still costs almost nothing); at the same time, only the drones that have begun a segment
        since are written (the others hold those values already). So the caller must not write
        into ``out`` itself.
        """
        if out is None:
            pos, vel, acc = (np.empty((3, self.n)) for _ in range(3))
            sample_segments(t_s, *self.segments, self._never_settled, False, pos, vel, acc)
            return pos.T, vel.T, acc.T
        filled = self._entry(out)
        pos, vel, acc = out
        begun, many = filled.begun, filled.begun_count > self.n
        if begun:
            filled.begun, filled.begun_count = [], 0
        if t_s == filled.t_s and not many:
            if begun:
                ids = begun[0] if len(begun) == 1 else np.concatenate(begun)
                resample_drones(t_s, ids, *self.segments, filled.settled, pos, vel, acc)
            return pos.T, vel.T, acc.T
        if t_s < filled.t_s:
            filled.settled.fill(False)  # back in time: write every drone
        filled.t_s = t_s
        sample_segments(t_s, *self.segments, filled.settled, True, pos, vel, acc)
        return pos.T, vel.T, acc.T

    def _entry(self, out: tuple[np.ndarray, ...]) -> _Filled:
        """The record of the buffers ``out`` (new ones replace the least recently used)."""
        for k, filled in enumerate(self._filled):
            if filled.out is out:
                self._filled.append(self._filled.pop(k))
                return filled
        if len(self._filled) == REUSED_BUFFER_SETS:
            self._filled.pop(0)
        filled = _Filled(out, np.zeros(self.n, dtype=bool))
        self._filled.append(filled)
        return filled

    def finished(self, t_s: float) -> np.ndarray:
        """(N,) True where the current segment has ended by ``t_s``."""
        return t_s - self.t0_s >= self._profile.duration_s
