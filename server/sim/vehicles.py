"""The drones' bodies: two fidelities behind one interface, every drone stepped at once.

:class:`Fleet` is what the engine drives. Each step it passes the setpoint sampled at the
start of the step (``sp_pos`` m, ``sp_vel`` m/s, ``sp_acc`` m/s^2, each (N,3)) and which
drones have their motors ``armed`` (N,); the fleet advances ``dt_s`` seconds.

* :class:`KinematicFleet` follows the setpoint exactly while it is feasible (the setpoint
  segments already respect the limits) and otherwise closes the gap within the speed and
  acceleration limits. For very large shows.
* :class:`DynamicFleet` is a rigid-body quadrotor per drone with four lagged motors, linear
  drag, gravity and ground contact, flown by a geometric (SE(3)) controller.

Common rules: a drone whose motors are off (not armed, or crashed) falls under gravity and,
once on the ground (``z = 0``), stays there at rest. :meth:`Fleet.crash` turns a drone's motors
off for good. Positions never go below the ground.

Battery (``battery_pct``, 100 when placed): the electrical power is momentum-theory rotor power
for the current total thrust plus avionics (:meth:`QuadrotorParams.power_w`), drawn from
``battery_wh``; avionics draw whenever the drone is not crashed. It only reports, it never
limits the flight.
"""

from __future__ import annotations

import numpy as np

from planner.limits import DroneLimits
from server.sim.quadrotor import GRAVITY_MPS2, QuadrotorParams

_EXACT_TOLERANCE_M = 1e-9


class Fleet:
    """State and bookkeeping common to both fidelities; subclasses implement :meth:`step`.

    Attributes (all numpy arrays over the N drones): ``pos``, ``vel`` (N,3) float64 in m and
    m/s; ``attitude`` (N,3,3) body-to-world rotation matrices; ``crashed``, ``on_ground`` (N,)
    bool; ``battery_pct`` (N,) float64.
    """

    def __init__(self, n: int, params: QuadrotorParams | None = None,
                 limits: DroneLimits | None = None) -> None:
        if n < 0:
            raise ValueError(f"number of drones must be >= 0, got {n}")
        self.n = n
        self.params = params or QuadrotorParams()
        self.limits = limits or DroneLimits()
        self.pos = np.zeros((n, 3))
        self.vel = np.zeros((n, 3))
        self.attitude = np.tile(np.eye(3), (n, 1, 1))
        self.crashed = np.zeros(n, dtype=bool)
        self.on_ground = np.ones(n, dtype=bool)
        self.battery_pct = np.full(n, 100.0)
        self._pct_per_joule = 100.0 / (self.params.battery_wh * 3600.0)

    def _ids(self, ids: np.ndarray) -> np.ndarray:
        ids = np.asarray(ids, dtype=np.intp).reshape(-1)
        if ids.size and (ids.min() < 0 or ids.max() >= self.n):
            raise ValueError(f"drone ids must be in 0..{self.n - 1}, got {ids.tolist()}")
        return ids

    def place(self, ids: np.ndarray, positions: np.ndarray) -> None:
        """Put drones ``ids`` at ``positions`` (k,3), at rest, level, not crashed, full battery."""
        ids = self._ids(ids)
        positions = np.asarray(positions, dtype=np.float64).reshape(-1, 3)
        if not np.all(np.isfinite(positions)):
            raise ValueError("place: positions must be finite")
        self.pos[ids] = positions
        self.pos[ids, 2] = np.maximum(positions[:, 2], 0.0)
        self.vel[ids] = 0.0
        self.attitude[ids] = np.eye(3)
        self.crashed[ids] = False
        self.on_ground[ids] = self.pos[ids, 2] <= 0.0
        self.battery_pct[ids] = 100.0

    def crash(self, ids: np.ndarray) -> None:
        """Turn the motors of drones ``ids`` off for good: they fall and stay on the ground."""
        self.crashed[self._ids(ids)] = True

    def step(self, dt_s: float, sp_pos: np.ndarray, sp_vel: np.ndarray, sp_acc: np.ndarray,
             armed: np.ndarray) -> None:
        raise NotImplementedError

    def _drain_battery(self, dt_s: float, thrust_n: np.ndarray) -> None:
        """Draw the power of total thrust ``thrust_n`` (N,) plus avionics for ``dt_s`` seconds."""
        watts = self.params.power_w(thrust_n)
        watts[self.crashed] = 0.0
        self.battery_pct -= watts * (dt_s * self._pct_per_joule)
        np.maximum(self.battery_pct, 0.0, out=self.battery_pct)


class KinematicFleet(Fleet):
    """Point masses that fly the setpoint itself whenever it is feasible.

    Each step the drone moves to where the setpoint will be at the end of the step
    (``sp_pos + sp_vel dt + sp_acc dt^2 / 2``, exact within one phase of a trapezoidal
    segment). A drone that is off its setpoint (placed elsewhere, or the setpoint jumped)
    instead closes the gap no faster than the braking distance allows, with its velocity
    change limited to ``max_accel_mps2 dt`` and its speed to the axis limits.
    """

    def step(self, dt_s: float, sp_pos: np.ndarray, sp_vel: np.ndarray, sp_acc: np.ndarray,
             armed: np.ndarray) -> None:
        powered = armed & ~self.crashed
        err = sp_pos - self.pos
        off = np.sum(err * err, axis=1) > _EXACT_TOLERANCE_M**2
        exact = powered & ~off
        new_vel = sp_vel + sp_acc * dt_s
        self.pos[exact] += (sp_vel[exact] + new_vel[exact]) * (0.5 * dt_s)
        self.vel[exact] = new_vel[exact]
        chasing = np.flatnonzero(powered & off)
        if chasing.size:
            self._chase(dt_s, chasing, err[chasing], sp_vel[chasing], sp_acc[chasing])
        falling = np.flatnonzero(~powered & ~self.on_ground)
        if falling.size:
            self._fall(dt_s, falling)
        self.vel[~powered & self.on_ground] = 0.0
        self._touch_ground()
        thrust = self.params.mass_kg * np.linalg.norm(sp_acc + [0.0, 0.0, GRAVITY_MPS2], axis=1)
        self._drain_battery(dt_s, np.where(powered, thrust, 0.0))

    def _chase(self, dt_s: float, ids: np.ndarray, err: np.ndarray, sp_vel: np.ndarray,
               sp_acc: np.ndarray) -> None:
        lim = self.limits
        gap = np.linalg.norm(err, axis=1)
        # Close the gap in one step if possible, else at the speed from which it can still stop.
        closing = np.minimum(1.0 / dt_s, np.sqrt(2.0 * lim.max_accel_mps2 / gap))
        wanted = sp_vel + 0.5 * dt_s * sp_acc + err * closing[:, None]
        change = wanted - self.vel[ids]
        max_change = lim.max_accel_mps2 * dt_s
        size = np.linalg.norm(change, axis=1)
        change *= np.minimum(1.0, max_change / np.maximum(size, 1e-300))[:, None]
        vel = self.vel[ids] + change
        horizontal = np.hypot(vel[:, 0], vel[:, 1])
        vel[:, :2] *= np.minimum(1.0, lim.max_speed_horizontal_mps
                                 / np.maximum(horizontal, 1e-300))[:, None]
        np.clip(vel[:, 2], -lim.max_speed_down_mps, lim.max_speed_up_mps, out=vel[:, 2])
        self.pos[ids] += 0.5 * dt_s * (self.vel[ids] + vel)
        self.vel[ids] = vel

    def _fall(self, dt_s: float, ids: np.ndarray) -> None:
        """Ballistic motion under gravity (no drag) for drones whose motors are off."""
        self.pos[ids] += self.vel[ids] * dt_s
        self.pos[ids, 2] -= 0.5 * GRAVITY_MPS2 * dt_s * dt_s
        self.vel[ids, 2] -= GRAVITY_MPS2 * dt_s

    def _touch_ground(self) -> None:
        below = self.pos[:, 2] <= 0.0
        self.pos[below, 2] = 0.0
        down = below & ((self.vel[:, 2] < 0) | self.crashed)
        self.vel[down] = 0.0
        self.on_ground = below
