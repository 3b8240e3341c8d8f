"""Velocity setpoints streamed from the ground: sent once in the drone's TDMA slot, never resent.

A script's ``set_velocity`` puts the setpoint in the drone's mailbox at the ground station
(a newer one replaces one not yet sent: only the latest matters). In the drone's next slot it
rides the slot's downlink packet, so it is lost exactly when that packet is lost (the link's
loss model), and it reaches the drone ``latency_s`` after the slot. A lost setpoint is simply
not applied; nothing is acknowledged or resent. So a ground-sent setpoint takes effect between
``latency_s`` and one TDMA frame plus ``latency_s`` after the call.
"""

from __future__ import annotations

from collections import deque

import numpy as np


class SetpointStream:
    """The ground station's velocity mailboxes and the setpoints in the air."""

    def __init__(self, n: int, latency_s: float) -> None:
        self.latency_s = latency_s
        self.pending = np.zeros(n, dtype=bool)
        self.velocity = np.zeros((n, 3))
        self.any_pending = False
        self.sent = np.zeros(n, dtype=np.int64)
        self.lost = np.zeros(n, dtype=np.int64)
        # batches in slot order: (arrive_s (k,), drones (k,), velocities (k, 3))
        self._in_air: deque[tuple[np.ndarray, np.ndarray, np.ndarray]] = deque()

    def post(self, drone: int, velocity: tuple[float, float, float]) -> None:
        """Queue ``velocity`` (m/s) for ``drone``'s next slot, replacing one not yet sent."""
        self.pending[drone] = True
        self.velocity[drone] = velocity
        self.any_pending = True

    def send(self, first: int, stop: int, slot_s: np.ndarray, lost: np.ndarray | None) -> None:
        """Drones ``first..stop-1`` have their slots at ``slot_s``; ``lost`` (or None: none
        lost) says which downlink packets are lost. Their pending setpoints go out."""
        ready = np.flatnonzero(self.pending[first:stop])
        if not ready.size:
            return
        drones = first + ready
        self.pending[drones] = False
        self.any_pending = bool(self.pending.any())
        self.sent[drones] += 1
        if lost is not None:
            gone = lost[ready]
            self.lost[drones[gone]] += 1
            ready, drones = ready[~gone], drones[~gone]
        if drones.size:
            self._in_air.append((slot_s[ready] + self.latency_s, drones,
                                 self.velocity[drones].copy()))

    def arrivals(self, t_s: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Setpoints that reached their drones by ``t_s``: drones (m,), velocities (m, 3) and
        arrival times (m,), in arrival order (a drone may appear more than once)."""
        parts = []
        while self._in_air:
            arrive_s, drones, vel = self._in_air[0]
            k = int(arrive_s.searchsorted(t_s, "right"))
            if k == 0:
                break
            parts.append((arrive_s[:k], drones[:k], vel[:k]))
            if k < arrive_s.size:
                self._in_air[0] = (arrive_s[k:], drones[k:], vel[k:])
                break
            self._in_air.popleft()
        if not parts:
            return np.empty(0, np.intp), np.empty((0, 3)), np.empty(0)
        return (np.concatenate([p[1] for p in parts]), np.concatenate([p[2] for p in parts]),
                np.concatenate([p[0] for p in parts]))

    @property
    def idle(self) -> bool:
        """No setpoint waits to be sent or is in the air."""
        return not self.any_pending and not self._in_air
