"""Velocity mode: drones that fly a streamed velocity setpoint instead of a segment.

Each drone in velocity mode has a target velocity (the last setpoint it received, from the
ground through the link or from its on-board controller) and a reference state (position,
velocity) that the fleet tracks exactly as it tracks a segment's setpoint. Every physics step
the reference velocity moves towards the target by at most ``max_accel_mps2 * dt`` (a vector
norm), so the reference's acceleration never exceeds the limit; the target is first capped:

* speed: the horizontal part to ``max_speed_horizontal_mps`` (direction kept), the vertical
  part to ``max_speed_up_mps`` / ``max_speed_down_mps``;
* geofence: per axis, the speed towards a face is at most the speed from which the drone still
  stops at the face in whole steps of braking at ``max_accel_mps2 / sqrt(3)`` per axis (the
  discrete braking curve; three axes braking at once stay within the limit), so the reference
  never leaves the fence, whatever the setpoints. The axes the fence slows get their velocity
  change first; the others share what is left of the step's ``max_accel_mps2 * dt``.

The reference position advances by the mean of the step's start and end velocities (exact for
a constant acceleration). One compiled pass over the drones in velocity mode does it all
(:mod:`server.sim.kernels.velocity`).
"""

from __future__ import annotations

import numpy as np

from planner.limits import DroneLimits, Geofence
from server.sim.kernels.velocity import step_velocity


class VelocityMode:
    """Target and reference state of every drone (only the ``active`` ones mean anything)."""

    def __init__(self, n: int, limits: DroneLimits, geofence: Geofence, timeout_s: float) -> None:
        self.limits = limits
        self.timeout_s = timeout_s
        self._lo = np.array(geofence.min_xyz, dtype=np.float64)
        self._hi = np.array(geofence.max_xyz, dtype=np.float64)
        self.active = np.zeros(n, dtype=bool)
        self.target = np.zeros((n, 3))
        self.pos = np.zeros((n, 3))
        self.vel = np.zeros((n, 3))
        self.acc = np.zeros((n, 3))
        self.last_setpoint_s = np.zeros(n)
        #: setpoints applied (received and taken) per drone
        self.applied = np.zeros(n, dtype=np.int64)

    def enter(self, ids: np.ndarray, pos: np.ndarray, vel: np.ndarray) -> None:
        """Drones ``ids`` (k,) start velocity mode from the reference state (k, 3) each."""
        self.active[ids] = True
        self.pos[ids] = pos
        self.vel[ids] = vel
        self.acc[ids] = 0.0

    def set_target(self, ids: np.ndarray, target: np.ndarray, t_s: float) -> None:
        """Drones ``ids`` received setpoints ``target`` (k, 3) m/s at ``t_s``."""
        self.target[ids] = target
        self.last_setpoint_s[ids] = t_s
        np.add.at(self.applied, ids, 1)

    def timed_out(self, t_s: float) -> np.ndarray:
        """Ids of active drones without a setpoint for longer than the timeout at ``t_s``."""
        return np.flatnonzero(self.active & (t_s - self.last_setpoint_s > self.timeout_s))

    def step(self, dt_s: float) -> np.ndarray:
        """Advance every active drone's reference by ``dt_s``; returns their ids (one compiled
        pass, :func:`server.sim.kernels.velocity.step_velocity`)."""
        ids = np.flatnonzero(self.active)
        if ids.size:
            lim = self.limits
            step_velocity(dt_s, ids, self.target, self.pos, self.vel, self.acc, self._lo,
                          self._hi, lim.max_speed_horizontal_mps, lim.max_speed_up_mps,
                          lim.max_speed_down_mps, lim.max_accel_mps2)
        return ids
